"""Generate a synthetic data set on disk (see dataset.py for the format).

    python -m perception.learning.generate --out data/synth --images 30000 --seed 0 --workers 2 [--spec randomised]

`--spec` names the distribution (`synth.SYNTH_SPECS`: "sim-look", what the committed checkpoints
were trained on, or "randomised"); the manifest records its name and every range in it.
Shard k is drawn from SeedSequence([seed, k]) alone, so the images do not depend on the number of
workers, and two data sets with different seeds share no random stream (the held-out rule).
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from tqdm import tqdm

from config import arguments
from perception.learning.dataset import shard_name, write_manifest, write_shard
from perception.learning.synth import SYNTH_SPECS, SynthSpec, synth_image


def shard_images(seed: int, shard: int, count: int, spec: SynthSpec = SynthSpec()) -> list:
    """The images of one shard: the one place the per-shard seeding rule lives."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, shard]))
    return [synth_image(rng, spec) for _ in range(count)]


def _make_shard(directory: str, seed: int, shard: int, count: int, spec_name: str) -> dict:
    write_shard(Path(directory) / shard_name(shard), shard_images(seed, shard, count, SYNTH_SPECS[spec_name]))
    return {"file": shard_name(shard), "images": count, "seed": [seed, shard]}


def generate(out: Path, images: int, seed: int, workers: int, shard_size: int, command: str, spec_name: str = "sim-look") -> dict:
    if images < 1 or workers < 1 or shard_size < 1:
        raise ValueError("--images, --workers and --shard-size must be positive")
    if spec_name not in SYNTH_SPECS:
        raise ValueError(f"unknown --spec {spec_name!r}; choose one of {', '.join(SYNTH_SPECS)}")
    out.mkdir(parents=True, exist_ok=True)
    counts = [min(shard_size, images - start) for start in range(0, images, shard_size)]
    shards: list[dict] = []
    started = time.perf_counter()
    with tqdm(total=images, unit="img", desc=f"generate {out}") as bar:
        if workers == 1:
            for k, count in enumerate(counts):
                shards.append(_make_shard(str(out), seed, k, count, spec_name))
                bar.update(count)
        else:
            with ProcessPoolExecutor(workers) as pool:
                jobs = [pool.submit(_make_shard, str(out), seed, k, c, spec_name) for k, c in enumerate(counts)]
                for job in as_completed(jobs):
                    shards.append(job.result())
                    bar.update(shards[-1]["images"])
    shards.sort(key=lambda s: s["seed"][1])
    spec = {"name": spec_name, **dataclasses.asdict(SYNTH_SPECS[spec_name])}
    write_manifest(out, shards, spec, command, time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
    disk = sum(f.stat().st_size for f in out.iterdir())
    return {"images": images, "seconds": time.perf_counter() - started, "bytes": disk}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=arguments.output_folder, required=True)
    parser.add_argument("--images", type=arguments.count, default=30000)
    parser.add_argument("--seed", type=arguments.count_or_none, default=0)
    parser.add_argument("--workers", type=arguments.count, default=2)
    parser.add_argument("--shard-size", type=arguments.count, default=200)
    parser.add_argument("--spec", choices=sorted(SYNTH_SPECS), default="sim-look", help="the image distribution (synth.SYNTH_SPECS)")
    args = parser.parse_args(argv)
    command = "python -m perception.learning.generate " + shlex.join(argv if argv is not None else sys.argv[1:])
    stats = generate(args.out, args.images, args.seed, args.workers, args.shard_size, command, args.spec)
    per_image_s = stats["seconds"] / stats["images"]
    print(
        f"{stats['images']} images in {stats['seconds']:.1f} s ({1000 * per_image_s:.1f} ms/image), "
        f"{stats['bytes'] / 1e6:.1f} MB ({stats['bytes'] / stats['images'] / 1e3:.1f} kB/image)"
    )


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
