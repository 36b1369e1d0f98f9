"""The on-disk synthetic data set: a versioned manifest plus numpy shards, no pickles.

Layout of `data/<name>/` (FORMAT_VERSION = 1):
  manifest.json   {"format": "handloom-synth", "format_version": 1, "images": N,
                   "shards": [{"file": "shard-00000.npz", "images": n, "seed": [seed, shard]}],
                   "spec": {"name": "sim-look" | "randomised", ...every field of that SynthSpec...},
                   "command": "...", "created_utc": "..."}
  shard-XXXXX.npz arrays, n images per shard:
    format_version      () int64
    png                 (bytes,) uint8   PNG files of the noise-free greyscale images, back to back
    png_offsets         (n+1,) int64     image k is png[png_offsets[k]:png_offsets[k+1]]
    image_trace_offsets (n+1,) int64     image k owns traces image_trace_offsets[k]..[k+1]-1
    trace_offsets       (T+1,) int64     trace m is trace_xy[trace_offsets[m]:trace_offsets[m+1]]
    trace_xy            (P, 2) float32   ordered centreline points (x = column, y = row), 2 px apart
    crossing_image      (K,) int32       image (within the shard) of each crossing
    crossing_cable      (K, 2) int32     cables of visits a and b (indices into the image's traces)
    crossing_index      (K, 2) int32     segment index of each visit along its trace
    crossing_t          (K, 2) float32   fraction along that segment
    crossing_xy         (K, 2) float32
    crossing_a_over     (K,) bool        visit a is the over strand
    crossing_over_share (K,) float32     share of the crossing's 3 x 3 pixels showing the over strand
A reader refuses any other version with a message saying how to regenerate.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from perception.learning.synth import Crossing, SynthImage

FORMAT = "handloom-synth"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"


class DatasetFormatError(ValueError):
    """The files are missing, damaged or written in another format version."""


def shard_name(index: int) -> str:
    return f"shard-{index:05d}.npz"


def write_shard(path: Path, images: list[SynthImage]) -> None:
    pngs = [_encode_png(s.image) for s in images]
    traces = [t for s in images for t in s.traces]
    rows = [(k, c) for k, s in enumerate(images) for c in s.crossings]
    np.savez(
        path,
        format_version=np.int64(FORMAT_VERSION),
        png=np.concatenate(pngs) if pngs else np.zeros(0, np.uint8),
        png_offsets=_offsets([len(p) for p in pngs]),
        image_trace_offsets=_offsets([len(s.traces) for s in images]),
        trace_offsets=_offsets([len(t) for t in traces]),
        trace_xy=np.vstack(traces).astype(np.float32) if traces else np.zeros((0, 2), np.float32),
        crossing_image=np.array([k for k, _ in rows], np.int32),
        crossing_cable=np.array([(c.cable_a, c.cable_b) for _, c in rows], np.int32).reshape(-1, 2),
        crossing_index=np.array([(c.index_a, c.index_b) for _, c in rows], np.int32).reshape(-1, 2),
        crossing_t=np.array([(c.t_a, c.t_b) for _, c in rows], np.float32).reshape(-1, 2),
        crossing_xy=np.array([c.xy for _, c in rows], np.float32).reshape(-1, 2),
        crossing_a_over=np.array([c.a_over for _, c in rows], bool),
        crossing_over_share=np.array([c.over_share for _, c in rows], np.float32),
    )


def write_manifest(directory: Path, shards: list[dict], spec: dict, command: str, created_utc: str) -> None:
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "images": int(sum(s["images"] for s in shards)),
        "shards": shards,
        "spec": spec,
        "command": command,
        "created_utc": created_utc,
    }
    (directory / MANIFEST).write_text(json.dumps(manifest, indent=1))


class SynthDataset:
    """Random access to the images of a data set directory; shards load on first use."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self.manifest = read_manifest(self.directory)
        counts = [int(s["images"]) for s in self.manifest["shards"]]
        self._starts = np.cumsum([0] + counts)
        self._load = lru_cache(maxsize=4)(self._load_shard)

    def __len__(self) -> int:
        return int(self._starts[-1])

    def __getitem__(self, index: int) -> SynthImage:
        if not 0 <= index < len(self):
            raise IndexError(f"image {index} out of range for {len(self)} images in {self.directory}")
        shard = int(np.searchsorted(self._starts, index, side="right") - 1)
        return _image_from(self._load(shard), index - int(self._starts[shard]))

    def _load_shard(self, shard: int) -> dict[str, np.ndarray]:
        path = self.directory / self.manifest["shards"][shard]["file"]
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (OSError, ValueError) as error:
            raise DatasetFormatError(f"cannot read shard {path}: {error}") from error
        version = int(arrays.get("format_version", -1))
        if version != FORMAT_VERSION:
            raise DatasetFormatError(_version_message(path, version))
        return arrays


def read_manifest(directory: Path) -> dict:
    path = Path(directory) / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError as error:
        raise DatasetFormatError(
            f"no data set at {directory}: {path} is missing; generate one with `python -m perception.learning.generate --out DIR`"
        ) from error
    except json.JSONDecodeError as error:
        raise DatasetFormatError(f"{path} is not valid JSON: {error}") from error
    if manifest.get("format") != FORMAT or manifest.get("format_version") != FORMAT_VERSION:
        raise DatasetFormatError(_version_message(path, manifest.get("format_version"), manifest.get("format")))
    return manifest


def _version_message(path: Path, version, fmt=FORMAT) -> str:
    return (
        f"{path} is format {fmt!r} version {version}; this reader reads {FORMAT!r} version "
        f"{FORMAT_VERSION}. Regenerate it with `python -m perception.learning.generate`."
    )


def _image_from(arrays: dict[str, np.ndarray], k: int) -> SynthImage:
    png = arrays["png"][arrays["png_offsets"][k] : arrays["png_offsets"][k + 1]]
    image = cv2.imdecode(png, cv2.IMREAD_UNCHANGED)
    if image is None:
        raise DatasetFormatError(f"image {k} of a shard does not decode as PNG")
    first, last = arrays["image_trace_offsets"][k : k + 2]
    bounds = arrays["trace_offsets"]
    traces = tuple(arrays["trace_xy"][bounds[m] : bounds[m + 1]] for m in range(first, last))
    rows = np.nonzero(arrays["crossing_image"] == k)[0]
    crossings = tuple(
        Crossing(
            cable_a=int(arrays["crossing_cable"][r, 0]),
            index_a=int(arrays["crossing_index"][r, 0]),
            t_a=float(arrays["crossing_t"][r, 0]),
            cable_b=int(arrays["crossing_cable"][r, 1]),
            index_b=int(arrays["crossing_index"][r, 1]),
            t_b=float(arrays["crossing_t"][r, 1]),
            xy=(float(arrays["crossing_xy"][r, 0]), float(arrays["crossing_xy"][r, 1])),
            a_over=bool(arrays["crossing_a_over"][r]),
            over_share=float(arrays["crossing_over_share"][r]),
        )
        for r in rows
    )
    return SynthImage(image, traces, crossings)


def _encode_png(image: np.ndarray) -> np.ndarray:
    ok, buffer = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("PNG encoding failed")
    return buffer.reshape(-1)


def _offsets(lengths: list[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(lengths, dtype=np.int64)]).astype(np.int64)
