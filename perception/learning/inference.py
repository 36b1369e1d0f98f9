"""Loading the committed models and running them on crops from `perception.tracing.crops`.

Checkpoints are read with `torch.load(weights_only=True)`: plain tensors and containers only, so a
checkpoint cannot run code. Models are loaded once per file and process (under a lock, so threads
that ask at once share one load); nothing is ever downloaded.

Speed lives here, not with the caller, so `perception.tracing.trace` is fast however it is called:
- The tracer runs in ONNX Runtime, on one thread of its own session: the network is exported from
  the checkpoint's eager module when the model loads (in memory, ~0.3 s), and a batch-1 step takes
  about 1.1 ms of CPU against 2.8 ms for frozen TorchScript (benchmarks/results/trace_speed.md).
  Such small work is fastest on one thread; on a busy machine more threads spin-wait for a core,
  and the caller's torch setting is never touched. `TracerModel.network` stays the eager module.
- An over/under look (a few crops) runs in torch on one intra-op thread (`one_torch_thread`): torch's
  setting is per calling thread (a new thread starts from the main thread's), so it is set around
  each call and restored, not set for the process: other torch users keep theirs.
"""

from __future__ import annotations

import io
import json
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import onnxruntime
import torch

from perception.learning.models import ModelConfig, OverUnderNet, TracerUNet
from perception.learning.training import CHECKPOINT_VERSION, CHECKSUMS, file_sha256
from perception.tracing.crops import CROSSING_CHANNELS, TRACER_CHANNELS, TracerCrop

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
DEFAULT_TRACER = MODELS_DIR / "tracer.pt"
DEFAULT_OVERUNDER = MODELS_DIR / "overunder.pt"


class CheckpointError(ValueError):
    """A model file is missing, unreadable, of another kind or of another checkpoint version."""


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run the enclosed torch work on one intra-op thread, then restore the calling thread's setting."""
    previous = torch.get_num_threads()
    if previous != 1:
        torch.set_num_threads(1)
    try:
        yield
    finally:
        if previous != 1:
            torch.set_num_threads(previous)


class TracerModel:
    """Next-point heatmaps for tracer crops (same 64 x 64 frame as the crop)."""

    def __init__(self, network: TracerUNet, checkpoint: dict, path: Path):
        self.network, self.checkpoint, self.path = network.eval(), checkpoint, path
        spec = checkpoint["sample_spec"]
        self.crop_px = int(spec["crop_px"])
        self.history_points = int(spec["history_points"])  # trace points the crop should be cut from
        self.step_px = float(spec["step_px"])
        self._session = _inference_session(self.network, self.crop_px)

    def predict(self, crop: TracerCrop) -> np.ndarray:
        """(crop_px, crop_px) float32 probabilities; pixel (r, c) is crop point (x=c, y=r)."""
        return self.predict_batch(crop.array[None])[0]

    def predict_batch(self, arrays: np.ndarray) -> np.ndarray:
        """(B, crop_px, crop_px) probabilities, on the session's one thread."""
        arrays = np.asarray(arrays, np.float32)
        if arrays.ndim != 4 or arrays.shape[1:] != (TRACER_CHANNELS, self.crop_px, self.crop_px):
            raise ValueError(f"tracer input must be (B, {TRACER_CHANNELS}, {self.crop_px}, {self.crop_px}), got {arrays.shape}")
        (logits,) = self._session.run(None, {_INPUT: np.ascontiguousarray(arrays)})
        return (0.5 * (1.0 + np.tanh(0.5 * logits[:, 0]))).astype(np.float32)  # the sigmoid, without overflow


_INPUT = "crop"


def _inference_session(network: TracerUNet, crop_px: int) -> onnxruntime.InferenceSession:
    """The network exported to ONNX (any batch size) and run by ONNX Runtime on one thread (heatmaps as the eager module's to ~1e-5)."""
    exported = io.BytesIO()
    example = torch.zeros(1, TRACER_CHANNELS, crop_px, crop_px)
    with warnings.catch_warnings(), torch.no_grad():
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        warnings.filterwarnings("ignore", category=FutureWarning)
        torch.onnx.export(
            network, (example,), exported, dynamo=False, input_names=[_INPUT], output_names=["logits"], dynamic_axes={_INPUT: {0: "batch"}}
        )
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = onnxruntime.GraphOptimizationLevel.ORT_ENABLE_ALL
    return onnxruntime.InferenceSession(exported.getvalue(), options, providers=["CPUExecutionProvider"])


class OverUnderModel:
    """P(over) for crossing crops, the validation-chosen threshold and the paper's confidence."""

    def __init__(self, network: OverUnderNet, checkpoint: dict, path: Path):
        self.network, self.checkpoint, self.path = network.eval(), checkpoint, path
        self.threshold = float(checkpoint["threshold"])
        self.crop_px = int(checkpoint["sample_spec"]["crossing_crop_px"])

    def probability_over(self, batch: np.ndarray) -> np.ndarray:
        """(B,) float32 probability that each crop's segment of interest is the over strand."""
        batch = np.asarray(batch, np.float32)
        if batch.ndim != 4 or batch.shape[1:] != (CROSSING_CHANNELS, self.crop_px, self.crop_px):
            raise ValueError(f"classifier input must be (B, {CROSSING_CHANNELS}, {self.crop_px}, {self.crop_px}), got {batch.shape}")
        with one_torch_thread(), torch.inference_mode():
            return torch.sigmoid(self.network(torch.from_numpy(batch))).numpy()

    def is_over(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p) >= self.threshold

    def confidence(self, p: np.ndarray) -> np.ndarray:
        """The paper's 0.5-1 scale: over 0.5 + 0.5 (p - t)/(1 - t), under 0.5 + 0.5 (t - p)/t."""
        p, t = np.asarray(p, np.float64), self.threshold
        return np.where(p >= t, 0.5 + 0.5 * (p - t) / (1 - t), 0.5 + 0.5 * (t - p) / t)


def load_tracer(path: str | Path | None = None) -> TracerModel:
    """The tracer (the committed default if `path` is None), loaded once per resolved file."""
    return _loaded(Path(path or DEFAULT_TRACER).resolve(), "tracer")


def load_overunder(path: str | Path | None = None) -> OverUnderModel:
    return _loaded(Path(path or DEFAULT_OVERUNDER).resolve(), "overunder")


_LOADED: dict[tuple[Path, str], TracerModel | OverUnderModel] = {}
_LOADING = threading.Lock()


def _loaded(path: Path, kind: str) -> TracerModel | OverUnderModel:
    """The cached model; the lock makes threads that ask for it at once wait for one load, not load twice."""
    with _LOADING:
        if (path, kind) not in _LOADED:
            _LOADED[path, kind] = _load(path, kind)
        return _LOADED[path, kind]


def read_checkpoint(path: Path, kind: str) -> dict:
    if not path.is_file():
        raise CheckpointError(f"{kind} checkpoint {path} does not exist; see perception/models/README.md for the commands that make it")
    _check_recorded_checksum(path, kind)
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many kinds for a damaged file
        raise CheckpointError(f"{kind} checkpoint {path} cannot be read ({type(error).__name__}: {error})") from error
    if not isinstance(checkpoint, dict) or checkpoint.get("kind") != kind:
        found = checkpoint.get("kind") if isinstance(checkpoint, dict) else type(checkpoint).__name__
        raise CheckpointError(f"{path} holds a {found!r} checkpoint, not {kind!r}")
    if checkpoint.get("checkpoint_version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {checkpoint.get('checkpoint_version')}; this code reads version {CHECKPOINT_VERSION}"
        )
    return checkpoint


def _check_recorded_checksum(path: Path, kind: str) -> None:
    """Where the checkpoint's folder records its checksum (the committed models do), the file must match it."""
    book = path.parent / CHECKSUMS
    if not book.is_file():
        return
    try:
        expected = json.loads(book.read_text()).get(path.name)
    except (json.JSONDecodeError, AttributeError) as error:
        raise CheckpointError(f"{book} is not a JSON object of file name -> sha256 ({error})") from None
    if expected is not None and file_sha256(path) != expected:
        raise CheckpointError(
            f"{kind} checkpoint {path} does not match the checksum recorded in {book}: the file was damaged or replaced"
            " (retrain with the command in perception/models/README.md, which records the new one)"
        )


def _load(path: Path, kind: str) -> TracerModel | OverUnderModel:
    checkpoint = read_checkpoint(path, kind)
    config = ModelConfig.from_dict(checkpoint["model_config"])
    network = TracerUNet(config) if kind == "tracer" else OverUnderNet(config)
    try:
        network.load_state_dict(checkpoint["state_dict"])
    except (RuntimeError, KeyError) as error:
        raise CheckpointError(f"{path}: weights do not fit the stored {kind} model config ({error})") from error
    return TracerModel(network, checkpoint, path) if kind == "tracer" else OverUnderModel(network, checkpoint, path)
