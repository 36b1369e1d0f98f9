"""Train the tracer UNet on synthetic data; keep the epoch with the best validation step accuracy.

    python -m perception.learning.train_tracer --data data/synth --val-data data/synth-val \\
        --out perception/models/tracer.pt --epochs 3

Loss: pixelwise BCE against a Gaussian (sigma 2 px) at the next point, as the paper. Unlike the
paper (Adam 1e-5 for 125 epochs on a GPU) we train on 2 CPU cores: AdamW with a one-cycle
schedule reaches its accuracy in a few epochs. Step accuracy = heatmap argmax within 5 px.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F

from config import arguments
from perception.learning.dataset import SynthDataset
from perception.learning.inference import read_checkpoint
from perception.learning.models import TRACER_CONFIGS, TracerUNet, parameter_count
from perception.learning.samples import SampleSpec, TracerSamples, tracer_sample_set
from perception.learning.training import (
    augmented_batches,
    command_line,
    data_record,
    one_cycle_optimiser,
    save_epoch,
    seed_everything,
    train_epoch,
    training_parser,
    training_record,
)

HIT_RADIUS_PX = 5.0
_GREY = 1


def heatmap_targets(targets_xy: torch.Tensor, crop_px: int, sigma_px: float) -> torch.Tensor:
    """(B, 1, crop, crop) Gaussians at crop coordinates (x = column, y = row)."""
    grid = torch.arange(crop_px, dtype=torch.float32)
    dx = grid[None, None, :] - targets_xy[:, 0, None, None]
    dy = grid[None, :, None] - targets_xy[:, 1, None, None]
    return torch.exp(-(dx**2 + dy**2) / (2 * sigma_px**2))[:, None]


def argmax_xy(heatmaps: torch.Tensor) -> torch.Tensor:
    """(B, 2) crop coordinates (x = column, y = row) of each (B, 1, H, W) heatmap's peak."""
    width = heatmaps.shape[-1]
    flat = heatmaps.flatten(1).argmax(1)
    return torch.stack([flat % width, flat // width], 1).float()


def evaluate(model: TracerUNet, samples: TracerSamples, spec: SampleSpec, batch: int, seed: int) -> dict:
    """Validation loss and step accuracy, with augmentation drawn from a fixed seed."""
    model.eval()
    rng, losses, errors = np.random.default_rng(seed), [], []
    with torch.inference_mode():
        for index, x in augmented_batches(samples.inputs, _GREY, batch, rng, shuffle=False):
            target = torch.from_numpy(samples.targets_xy[index])
            logits = model(x)
            losses.append(
                F.binary_cross_entropy_with_logits(logits, heatmap_targets(target, spec.crop_px, spec.label_sigma_px)).item() * len(index)
            )
            error = torch.linalg.norm(argmax_xy(logits) - target, dim=1)
            errors.append(error.numpy())
    error = np.concatenate(errors)
    return {
        "loss": float(np.sum(losses) / len(samples)),
        "step_accuracy": float(np.mean(error <= HIT_RADIUS_PX)),
        "median_error_px": float(np.median(error)),
        "samples": len(samples),
    }


def train(args: argparse.Namespace, command: str) -> dict:
    rng = seed_everything(args.seed, args.threads)
    spec = SampleSpec()
    train_data, val_data = SynthDataset(args.data), SynthDataset(args.val_data)
    train_images = min(len(train_data), args.images) if args.images else len(train_data)
    per_image = int(np.ceil(args.train_samples / train_images))
    train_set = tracer_sample_set(train_data, range(train_images), per_image, args.seed, spec, "train samples")
    val_images = min(len(val_data), max(1, args.val_samples // 4))
    val_set = tracer_sample_set(val_data, range(val_images), 4, args.seed + 1, spec, "val samples")
    model = TracerUNet(TRACER_CONFIGS[args.model])
    if args.init:
        model.load_state_dict(initial_weights(args.init, args.model))
    batches = int(np.ceil(len(train_set) / args.batch))
    optimiser, schedule = one_cycle_optimiser(model, args.lr, args.epochs * batches)
    print(f"{args.model} tracer: {parameter_count(model)} parameters; {len(train_set)} train / {len(val_set)} val samples")
    history, best, started = [], None, time.perf_counter()
    for epoch in range(1, args.epochs + 1):
        train_epoch(
            model,
            augmented_batches(train_set.inputs, _GREY, args.batch, rng, shuffle=True),
            lambda index, x: F.binary_cross_entropy_with_logits(
                model(x), heatmap_targets(torch.from_numpy(train_set.targets_xy[index]), spec.crop_px, spec.label_sigma_px)
            ),
            optimiser,
            schedule,
            total=batches,
            desc=f"epoch {epoch}/{args.epochs}",
        )
        figures = {"epoch": epoch, **evaluate(model, val_set, spec, 256, args.seed + 2)}
        history.append(figures)
        print(
            f"epoch {epoch}: val loss {figures['loss']:.4f}, step accuracy {figures['step_accuracy']:.3f}, "
            f"median error {figures['median_error_px']:.2f} px"
        )
        training = training_record(args, command, len(train_set), time.perf_counter() - started)
        data = {"train": data_record(train_data, train_images), "val": data_record(val_data, val_images)}
        common = dict(kind="tracer", model=model, model_name=args.model, sample_spec=spec, training=training, data=data)
        best = save_epoch(args, "tracer", epoch, figures, history, best, "step_accuracy", common)
    return {"best": best, "history": history}


def initial_weights(path: Path, model_name: str) -> dict:
    """The weights of a tracer checkpoint to start from (fine-tuning); it must be of the model being trained."""
    checkpoint = read_checkpoint(Path(path), "tracer")
    if checkpoint.get("model_name") != model_name:
        raise SystemExit(f"--init {path} holds a {checkpoint.get('model_name')!r} tracer, not the {model_name!r} model being trained")
    return checkpoint["state_dict"]


def parser() -> argparse.ArgumentParser:
    p = training_parser(__doc__, out="perception/models/tracer.pt", checkpoint_dir="runs/train_tracer", epochs=3, models=TRACER_CONFIGS)
    p.add_argument("--train-samples", type=arguments.count, default=100_000)
    p.add_argument("--val-samples", type=arguments.count, default=4000)
    p.add_argument("--init", type=Path, help="start from this tracer checkpoint's weights (fine-tuning) instead of random ones")
    return p


def main(argv: list[str] | None = None) -> dict:
    args = parser().parse_args(argv)
    if args.epochs < 1 or args.train_samples < 1 or args.batch < 1:
        raise SystemExit("--epochs, --train-samples and --batch must be positive")
    return train(args, command_line("perception.learning.train_tracer", argv))


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
