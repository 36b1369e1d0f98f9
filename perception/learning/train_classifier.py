"""Train the over/under classifier; choose its threshold on the validation split.

    python -m perception.learning.train_classifier --data data/synth --val-data data/synth-val \\
        --out perception/models/overunder.pt --epochs 6

Each epoch ends with a validation pass; the epoch with the best validation accuracy (at its own
best threshold) is kept. The threshold is swept over [0.05, 0.95] in steps of 0.01 as the paper
did, and stored in the checkpoint with the paper's confidence rule.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from torch.nn import functional as F

from config import arguments
from perception.learning.dataset import SynthDataset
from perception.learning.models import CLASSIFIER_CONFIGS, OverUnderNet, parameter_count
from perception.learning.samples import CrossingSamples, SampleSpec, crossing_sample_set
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

THRESHOLDS = np.round(np.arange(0.05, 0.951, 0.01), 2)
CONFIDENCE_RULE = "over: 0.5 + 0.5 (p - t) / (1 - t); under: 0.5 + 0.5 (t - p) / t"
_GREY = 2


def choose_threshold(p_over: np.ndarray, over: np.ndarray) -> tuple[float, float]:
    """(threshold, accuracy): the sweep's most accurate threshold, ties going to the one nearest 0.5."""
    accuracy = np.array([np.mean((p_over >= t) == over) for t in THRESHOLDS])
    best = np.flatnonzero(accuracy >= accuracy.max() - 1e-12)
    pick = best[np.argmin(np.abs(THRESHOLDS[best] - 0.5))]
    return float(THRESHOLDS[pick]), float(accuracy[pick])


def predict(model: OverUnderNet, samples: CrossingSamples, batch: int, seed: int) -> np.ndarray:
    """P(over) for every sample, augmentation drawn from a fixed seed."""
    model.eval()
    out = []
    with torch.inference_mode():
        for _, x in augmented_batches(samples.inputs, _GREY, batch, np.random.default_rng(seed), shuffle=False):
            out.append(torch.sigmoid(model(x)).numpy())
    return np.concatenate(out)


def train(args: argparse.Namespace, command: str) -> dict:
    rng = seed_everything(args.seed, args.threads)
    spec = SampleSpec()
    train_data, val_data = SynthDataset(args.data), SynthDataset(args.val_data)
    train_images = min(len(train_data), args.images) if args.images else len(train_data)
    val_images = min(len(val_data), args.val_images)
    train_set = crossing_sample_set(train_data, range(train_images), args.seed, spec, "train samples")
    val_set = crossing_sample_set(val_data, range(val_images), args.seed + 1, spec, "val samples")
    model = OverUnderNet(CLASSIFIER_CONFIGS[args.model])
    batches = int(np.ceil(len(train_set) / args.batch))
    optimiser, schedule = one_cycle_optimiser(model, args.lr, args.epochs * batches)
    labels = torch.from_numpy(train_set.over.astype(np.float32))
    print(
        f"{args.model} classifier: {parameter_count(model)} parameters; {len(train_set)} train / "
        f"{len(val_set)} val samples ({train_set.over.mean():.2f} over)"
    )
    history, best, started = [], None, time.perf_counter()
    for epoch in range(1, args.epochs + 1):
        train_epoch(
            model,
            augmented_batches(train_set.inputs, _GREY, args.batch, rng, shuffle=True),
            lambda index, x: F.binary_cross_entropy_with_logits(model(x), labels[index]),
            optimiser,
            schedule,
            total=batches,
            desc=f"epoch {epoch}/{args.epochs}",
        )
        p_over = predict(model, val_set, 512, args.seed + 2)
        threshold, accuracy = choose_threshold(p_over, val_set.over)
        val_loss = F.binary_cross_entropy(
            torch.from_numpy(p_over).clamp(1e-6, 1 - 1e-6), torch.from_numpy(val_set.over.astype(np.float32))
        ).item()
        figures = {
            "epoch": epoch,
            "loss": val_loss,
            "accuracy": accuracy,
            "threshold": threshold,
            "accuracy_at_0.5": float(np.mean((p_over >= 0.5) == val_set.over)),
            "samples": len(val_set),
        }
        history.append(figures)
        print(f"epoch {epoch}: val loss {val_loss:.4f}, accuracy {accuracy:.4f} at threshold {threshold:.2f}")
        training = training_record(args, command, len(train_set), time.perf_counter() - started)
        data = {"train": data_record(train_data, train_images), "val": data_record(val_data, val_images)}
        common = dict(
            kind="overunder",
            model=model,
            model_name=args.model,
            sample_spec=spec,
            training=training,
            data=data,
            threshold=threshold,
            confidence_rule=CONFIDENCE_RULE,
        )
        best = save_epoch(args, "overunder", epoch, figures, history, best, "accuracy", common)
    return {"best": best, "history": history}


def parser() -> argparse.ArgumentParser:
    p = training_parser(
        __doc__, out="perception/models/overunder.pt", checkpoint_dir="runs/train_classifier", epochs=6, models=CLASSIFIER_CONFIGS
    )
    p.add_argument("--val-images", type=arguments.count, default=2000)
    return p


def main(argv: list[str] | None = None) -> dict:
    args = parser().parse_args(argv)
    if args.epochs < 1 or args.batch < 1:
        raise SystemExit("--epochs and --batch must be positive")
    return train(args, command_line("perception.learning.train_classifier", argv))


if __name__ == "__main__":
    from config.numerics import hold_numpy_to_avx2

    hold_numpy_to_avx2()
    main()
