"""Speed of `perception.tracing.trace` as a library user gets it: a fresh process with no thread setting of its own.

    .venv/bin/python benchmarks/trace_speed.py --repeats 3

The scene is a held-out simulated D1 scene (the renderer and seed set of benchmarks/tracing.py)
whose cable the learned tracer follows for about its whole 3 m. Each run starts a new Python
process that imports perception.tracing and traces it: the first call (torch import, checkpoint
load, the export to ONNX Runtime) and then warm traces. Three conditions: alone on one core; on that core beside a
pure-Python busy loop (each gets about half the core); unpinned, beside numpy matrix products pinned
to the other core (the busy 2-core machine of issue 22, where torch would use two threads by
default). One more warm trace with timers around the tracer's parts says where each millisecond of
a step goes. Writes benchmarks/results/trace_speed.md.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "trace_speed.md"
SCENE = ("D1", 1001)  # held out (benchmarks/tracing.py FIRST_SEED); its learned trace runs 253 steps of 12 px
FULL_TRACE_STEPS = 258  # 3 m at 1032 px/m in 12 px steps (benchmarks/tracing.py's full trace)
WARM_TRACES = 5
FORWARDS = 200  # batch-1 network calls timed per form
BUSY_LOOP = "while True:\n    pass"
BUSY_MATMUL = "import numpy as np\na = np.random.rand(800, 800)\nwhile True:\n    a @ a"
CONDITIONS = {  # name: (worker's cores or None for all, the busy process's code, its cores)
    "alone on one core": ({0}, None, None),
    "one core shared with a busy loop": ({0}, BUSY_LOOP, {0}),
    "unpinned, numpy matmul busy on the other core": (None, BUSY_MATMUL, {1}),
}
PARTS = (  # (label, where the timed function lives, its name); a part's time excludes the timed parts it calls
    ("image preparation (once per trace)", "perception.tracing", "prepare"),
    ("analytic start (first 5 points)", "perception.tracing.learned", "trace_analytic"),
    ("crop: rotate and cut the image (warpAffine)", "perception.tracing.crops", "_warp"),
    ("crop: set-up, trace so far drawn", "perception.tracing.learned", "tracer_input"),
    ("network forward (tensor in, sigmoid out)", "perception.learning.inference:TracerModel", "predict"),
    ("heatmap x cable mask, argmax, confidence", "perception.tracing.learned:LearnedStepper", "next_point"),
    ("stop rules (edge, endpoint, retrace, budget)", "perception.tracing.stopping", "stop_reason"),
    ("cable-ahead check", "perception.tracing.stopping", "cable_ahead"),
)
REST = "rest of the loop (bookkeeping, start snap, tip)"


def worker(scene_path: Path) -> dict:
    """Runs in the fresh process: nothing here touches torch's settings."""
    scene = np.load(scene_path)
    image, start, endpoints = scene["image"], scene["start_xy"], scene["endpoints"]
    started = time.perf_counter()
    import perception.tracing as tracing

    import_s = time.perf_counter() - started
    started, started_cpu = time.perf_counter(), time.process_time()
    first = tracing.trace(image, start, endpoints=endpoints)
    first_s, first_cpu_s = time.perf_counter() - started, time.process_time() - started_cpu
    warm, warm_cpu_s = [], []
    for _ in range(WARM_TRACES):
        started_cpu = time.process_time()
        warm.append(tracing.trace(image, start, endpoints=endpoints))
        warm_cpu_s.append(time.process_time() - started_cpu)
    import torch

    threads_after = torch.get_num_threads()
    parts, steps = _timed_parts(tracing, image, start, endpoints)
    return {
        "import_s": import_s,
        "first_s": first_s,
        "first_cpu_s": first_cpu_s,
        "warm_s": float(np.median([r.elapsed_s for r in warm])),
        "warm_cpu_s": float(np.median(warm_cpu_s)),
        "steps": first.steps,
        "same_trace": all(np.array_equal(r.points, first.points) for r in warm),
        "threads_after": threads_after,
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "parts_ms_per_step": {k: 1000 * v / steps for k, v in parts.items()},
        "forward_ms": _forward_ms(image, start),
        "scope_us": _scope_us(),
    }


def _timed_parts(tracing, image, start, endpoints) -> tuple[dict[str, float], int]:
    """One trace with a CPU-time timer around each part; a part's own time excludes the timed parts inside it.

    CPU time of this thread (the tracer's only one: inference runs on one torch thread), so other jobs
    on a shared core do not land in whichever part they interrupted.
    """
    import importlib

    own: dict[str, float] = defaultdict(float)
    stack: list[list] = []

    def timed(label, function):
        def wrapper(*args, **kwargs):
            stack.append([label, 0.0])
            began = time.thread_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent = time.thread_time() - began
                _, inner = stack.pop()
                own[label] += spent - inner
                if stack:
                    stack[-1][1] += spent

        return wrapper

    with contextlib.ExitStack() as restore:
        for label, where, name in PARTS:
            module, _, attribute_of = where.partition(":")
            owner = importlib.import_module(module)
            owner = getattr(owner, attribute_of) if attribute_of else owner
            original = getattr(owner, name)
            restore.callback(setattr, owner, name, original)
            setattr(owner, name, timed(label, original))
        began = time.thread_time()
        result = tracing.trace(image, start, endpoints=endpoints)
        total = time.thread_time() - began
    own[REST] = total - sum(own.values())
    return {**own, "whole step": total}, result.steps


def _forward_ms(image, start) -> dict[str, float]:
    """Median batch-1 CPU time of the eager module and of the ONNX Runtime session that `trace` uses, both on one thread."""
    import torch

    from perception.learning.inference import load_tracer, one_torch_thread
    from perception.tracing.crops import tracer_input

    model = load_tracer()
    crop = tracer_input(image, np.array([start, np.asarray(start) + [12.0, 0.0]]), crop_px=model.crop_px)
    batch = torch.from_numpy(crop.array[None])

    def median_ms(call) -> float:
        times = []
        for _ in range(FORWARDS):
            began = time.thread_time()
            call()
            times.append(time.thread_time() - began)
        return 1000 * float(np.median(times))

    with one_torch_thread(), torch.inference_mode():
        eager = median_ms(lambda: model.network(batch))
    return {"eager module": eager, "ONNX Runtime, one thread (as trace runs it)": median_ms(lambda: model.predict(crop))}


def _scope_us() -> float:
    """CPU time of entering and leaving the one-thread scope (a real set and restore where torch's default is 2)."""
    from perception.learning.inference import one_torch_thread

    repeats = 10000
    began = time.thread_time()
    for _ in range(repeats):
        with one_torch_thread():
            pass
    return 1e6 * (time.thread_time() - began) / repeats


def make_scene(folder: Path) -> Path:
    sys.path.insert(0, str(ROOT))
    from benchmarks.tracing import held_out_case

    case = held_out_case(*SCENE)
    path = folder / "scene.npz"
    np.savez(path, image=case.image, start_xy=case.start_xy, endpoints=case.endpoints)
    return path


def run_worker(scene: Path, cores: set[int] | None) -> dict:
    """A fresh interpreter, its cores fixed before it starts (as taskset -c would)."""
    pin = (lambda: os.sched_setaffinity(0, cores)) if cores else None
    done = subprocess.run(
        [sys.executable, __file__, "--worker", str(scene)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        preexec_fn=pin,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"the trace worker failed (exit {done.returncode}):\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


@contextlib.contextmanager
def busy(code: str | None, cores: set[int] | None):
    if code is None:
        yield
        return
    process = subprocess.Popen([sys.executable, "-c", code], preexec_fn=lambda: os.sched_setaffinity(0, cores))
    try:
        time.sleep(0.5)  # let it start spinning first
        yield
    finally:
        process.kill()
        process.wait()


def report(runs: dict[str, list[dict]], command: str, elapsed_s: float, loads: list[str], machine: str) -> str:
    def median(condition: str, key: str) -> float:
        return float(np.median([r[key] for r in runs[condition]]))

    steps = runs[next(iter(runs))][0]["steps"]
    lines = [
        "# Tracing speed inside the library",
        "",
        f"`{command}` on {machine} ({os.cpu_count()} cores, shared with other jobs), {datetime.date.today()}, "
        f"{elapsed_s:.0f} s; load average {loads[0]} at the start, {loads[-1]} at the end.",
        f"Held-out scene {SCENE[0]} seed {SCENE[1]}: the learned tracer follows it for {steps} steps "
        f"(a full 3 m trace is {FULL_TRACE_STEPS}). Each run is a fresh process calling `perception.tracing.trace` with no "
        f"thread setting of its own; medians of {len(runs[next(iter(runs))])} runs per condition (each run: the median of "
        f"{WARM_TRACES} warm traces).",
        "",
        "Wall time is what a caller waits; CPU time is this process's own (all its threads), about what the trace takes on a",
        "core nobody else uses: the shared machine's other jobs lengthen the first, hardly the second.",
        "",
        f"| condition | first call, with torch import and model load: wall s (CPU s) | warm trace: wall s (CPU s) | "
        f"full 3 m trace ({FULL_TRACE_STEPS} steps): wall s (CPU s) | ms per step, wall | torch threads after (its default) | "
        "one-thread scope, enter + leave (CPU µs) | each run's warm wall s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for condition, results in runs.items():
        warm, warm_cpu = median(condition, "warm_s"), median(condition, "warm_cpu_s")
        per_full = FULL_TRACE_STEPS / steps
        threads = ", ".join(str(t) for t in sorted({r["threads_after"] for r in results}))
        each = ", ".join(f"{r['warm_s']:.2f}" for r in results)
        lines.append(
            f"| {condition} | {median(condition, 'first_s'):.2f} ({median(condition, 'first_cpu_s'):.2f}) | {warm:.2f} ({warm_cpu:.2f}) | "
            f"{warm * per_full:.2f} ({warm_cpu * per_full:.2f}) | {1000 * warm / steps:.2f} | {threads} | "
            f"{median(condition, 'scope_us'):.2f} | {each} |"
        )
    alone = runs[next(iter(runs))]
    parts = {key: float(np.median([r["parts_ms_per_step"][key] for r in alone])) for key in [p[0] for p in PARTS] + [REST, "whole step"]}
    lines += [
        "",
        f"## Where a step's time goes ({next(iter(runs))}: CPU time, one instrumented warm trace per run, medians)",
        "",
        "| part | ms per step | share |",
        "| --- | --- | --- |",
    ]
    whole = parts.pop("whole step")
    for label, value in parts.items():
        lines.append(f"| {label} | {value:.3f} | {100 * value / whole:.0f} % |")
    lines.append(f"| whole step (instrumented) | {whole:.3f} | 100 % |")
    forms = {key: float(np.median([r["forward_ms"][key] for r in alone])) for key in alone[0]["forward_ms"]}
    lines += ["", "## The network, batch 1, one thread (CPU ms per call, median)", "", "| form | ms |", "| --- | --- |"]
    lines += [f"| {form} | {ms:.2f} |" for form, ms in forms.items()]
    same = all(r["same_trace"] for results in runs.values() for r in results)
    lines += ["", f"Every warm trace gave the same points as the run's first: {'yes' if same else 'NO'}."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="fresh processes per condition")
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker)))
        return
    if not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2:
        raise SystemExit("this benchmark pins processes to cores 0 and 1: it needs Linux and at least 2 cores")
    sys.path.insert(0, str(ROOT))
    from benchmarks.untangling import this_machine

    command = ".venv/bin/python benchmarks/trace_speed.py " + " ".join(sys.argv[1:])
    started = time.perf_counter()
    loads = [" ".join(Path("/proc/loadavg").read_text().split()[:3])]
    runs: dict[str, list[dict]] = {name: [] for name in CONDITIONS}
    with tempfile.TemporaryDirectory() as folder:
        scene = make_scene(Path(folder))
        for repeat in range(args.repeats):  # conditions interleaved, so changing machine load reaches all alike
            for name, (cores, code, busy_cores) in CONDITIONS.items():
                with busy(code, busy_cores):
                    runs[name].append(run_worker(scene, cores))
                print(f"run {repeat + 1}/{args.repeats} {name}: warm {runs[name][-1]['warm_s']:.2f} s", flush=True)
    loads.append(" ".join(Path("/proc/loadavg").read_text().split()[:3]))
    text = report(runs, command.strip(), time.perf_counter() - started, loads, this_machine())
    RESULT.write_text(text)
    print(text)


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
