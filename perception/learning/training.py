"""What the two training CLIs share: seeding, batching with augmentation, the optimiser and its epoch, checkpoint writing.

A checkpoint is a plain dict (loadable with `torch.load(weights_only=True)`):
  checkpoint_version, kind ("tracer" | "overunder"), model_name, model_config, state_dict,
  sample_spec, training {command, seed, epochs, batch, lr, samples, seconds}, data {train, val},
  validation {per-epoch figures and the chosen epoch's}, and for the classifier the threshold.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import random
import shlex
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from config import arguments
from perception.learning.dataset import SynthDataset
from perception.learning.synth import augment

CHECKPOINT_VERSION = 1


def seed_everything(seed: int, threads: int) -> np.random.Generator:
    """Fix every random source (and the thread count: results depend on it) for a reproducible run."""
    random.seed(seed)
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    return np.random.default_rng(seed)


def augmented_batches(
    inputs: np.ndarray, grey_channel: int, batch: int, rng: np.random.Generator, *, shuffle: bool
) -> Iterator[tuple[np.ndarray, torch.Tensor]]:
    """(indices, float inputs) batches; the greyscale channel gets fresh `augment` noise each time."""
    order = rng.permutation(len(inputs)) if shuffle else np.arange(len(inputs))
    for start in range(0, len(order), batch):
        index = np.sort(order[start : start + batch])
        x = inputs[index].astype(np.float32) / 255.0
        x[:, grey_channel] = augment(x[:, grey_channel], rng)
        yield index, torch.from_numpy(x)


def one_cycle_optimiser(model: torch.nn.Module, lr: float, total_steps: int):
    """(AdamW, its one-cycle schedule over `total_steps`): both trainers warm up for 15 % of the run, then anneal."""
    optimiser = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=1e-4)
    return optimiser, torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=lr, total_steps=total_steps, pct_start=0.15)


def train_epoch(
    model: torch.nn.Module,
    batches: Iterator[tuple[np.ndarray, torch.Tensor]],
    loss_of: Callable[[np.ndarray, torch.Tensor], torch.Tensor],
    optimiser,
    schedule,
    *,
    total: int,
    desc: str,
) -> list[float]:
    """One optimiser step a batch, `loss_of(indices, inputs)` giving its loss; returns the losses, in order."""
    model.train()
    losses = []
    bar = tqdm(batches, total=total, desc=desc, unit="batch")
    for index, x in bar:
        loss = loss_of(index, x)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        schedule.step()
        losses.append(loss.item())
        bar.set_postfix(loss=f"{losses[-1]:.4f}")
    return losses


def training_record(args, command: str, train_samples: int, seconds: float) -> dict:
    """How a checkpoint was trained, as both training scripts store it beside the weights."""
    return {
        "command": command,
        "seed": args.seed,
        "epochs": args.epochs,
        "batch": args.batch,
        "lr": args.lr,
        "threads": args.threads,
        "train_samples": train_samples,
        "seconds": round(seconds, 1),
    }


def data_record(dataset: SynthDataset, used_images: int) -> dict:
    manifest = dataset.manifest
    return {
        "path": str(dataset.directory),
        "format_version": manifest["format_version"],
        "images": manifest["images"],
        "images_used": used_images,
        "seed": manifest["shards"][0]["seed"][0] if manifest["shards"] else None,
        "command": manifest["command"],
        "spec": manifest["spec"].get("name", "sim-look"),  # data sets written before specs had names are sim-look
    }


def command_line(module: str, argv: list[str] | None) -> str:
    """The reproducing command, as recorded in the checkpoint."""
    return f"python -m {module} " + shlex.join(sys.argv[1:] if argv is None else argv)


def save_checkpoint(
    path: Path, *, kind: str, model: torch.nn.Module, model_name: str, sample_spec, training: dict, data: dict, validation: dict, **extra
) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "checkpoint_version": CHECKPOINT_VERSION,
        "kind": kind,
        "model_name": model_name,
        "model_config": model.config.as_dict(),
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
        "sample_spec": dataclasses.asdict(sample_spec),
        "training": training,
        "data": data,
        "validation": validation,
        **extra,
    }
    temporary = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, temporary)
    temporary.replace(path)
    record_checksum(path)


CHECKSUMS = "checksums.json"  # beside the checkpoints: name -> sha256 of the file as written


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def record_checksum(path: Path) -> None:
    """Note the checkpoint's checksum beside it, so a file damaged or swapped later is refused by name."""
    book = path.parent / CHECKSUMS
    sums = json.loads(book.read_text()) if book.is_file() else {}
    sums[path.name] = file_sha256(path)
    book.write_text(json.dumps(dict(sorted(sums.items())), indent=2) + "\n")


def training_parser(description: str, *, out: str, checkpoint_dir: str, epochs: int, models) -> argparse.ArgumentParser:
    """The options both training CLIs share; each adds its own sample counts."""
    p = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", type=Path, default=Path("data/synth"))
    p.add_argument("--val-data", type=Path, default=Path("data/synth-val"))
    p.add_argument("--out", type=arguments.output_file, default=Path(out))
    p.add_argument("--checkpoint-dir", type=arguments.output_folder, default=Path(checkpoint_dir))
    p.add_argument("--epochs", type=arguments.count, default=epochs)
    p.add_argument("--images", type=arguments.count_or_none, default=0, help="use only the first N training images (0: all)")
    p.add_argument("--batch", type=arguments.count, default=64)
    p.add_argument("--lr", type=arguments.positive, default=2e-3)
    p.add_argument("--model", choices=sorted(models), default="small")
    p.add_argument("--seed", type=arguments.count_or_none, default=0)
    p.add_argument("--threads", type=arguments.count, default=2)
    return p


def save_epoch(args, stem: str, epoch: int, figures: dict, history: list, best: dict | None, score: str, common: dict) -> dict:
    """Checkpoint this epoch, and overwrite `args.out` when its `score` figure is the best so far."""
    save_checkpoint(args.checkpoint_dir / f"{stem}-epoch{epoch}.pt", validation={"history": history, "chosen": figures}, **common)
    if best is None or figures[score] > best[score]:
        best = figures
        save_checkpoint(args.out, validation={"history": history, "chosen": best}, **common)
    return best
