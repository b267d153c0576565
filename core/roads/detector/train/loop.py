"""The training loop: random crops with augmentation, BCE + Dice, Adam, validation, checkpoints.

Determinism: the weights are initialised from `seed`; the crops of epoch ``e`` come from
``numpy.random.default_rng([seed, e])``, so a resumed run draws the same crops as an
uninterrupted one. With a time budget (``minutes``) the learning-rate schedule and the number
of steps follow the clock, so two runs agree only as far as the machine's speed does.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from delineate.core.errors import InvalidInputError, InvalidParameterError, OutputExistsError
from delineate.core.roads.detector.datasets import Tile
from delineate.core.roads.detector.train.metrics import Counts, centerline_counts, pixel_counts, skeleton
from delineate.core.roads.detector.train.network import MULTIPLE, RoadUNet, count_parameters

__all__ = ["CHECKPOINT", "TrainConfig", "TrainResult", "check_checkpoint", "predict", "train", "validate"]

Progress = Callable[[str, int, int], None]
Log = Callable[[str], None]

#: Probability thresholds tried on the validation split (the best is the suggested one).
THRESHOLDS = tuple(round(0.3 + 0.05 * i, 2) for i in range(9))
#: The checkpoint's file name in the checkpoint folder.
CHECKPOINT = "last.pt"


@dataclass
class TrainConfig:
    """Settings of a training run (the ones in ``SHAPING`` are checked on resume).

    Attributes
    ----------
    resolution_m : float
        Working resolution in metres per pixel; tiles are resampled to it.
    epochs : int or None
        Stop after this many epochs (an epoch: as many crops as cover the training pixels once).
    minutes : float or None
        Stop when this much training time (minutes, validation not counted) is spent.
    batch : int
        Crops per optimiser step.
    crop : int
        Side of a training crop in pixels (a multiple of 16).
    val_fraction : float
        Share of each source's tiles held out for validation, in [0, 1).
    seed : int
        Seed of the weights and of the crops.
    base_channels : int
        Channels of the U-Net's top level.
    lr : float
        Adam's peak learning rate.
    threads : int
        PyTorch threads.
    tolerance_m : float
        Centre-line match tolerance of the validation, in metres.
    topology_weight : float
        Weight in [0, 1) of the soft clDice term (:func:`_cldice`) in the loss, the rest
        going to BCE + Dice; 0 (the shipped recipe) leaves it out.
    """

    resolution_m: float = 1.0
    epochs: int | None = None
    minutes: float | None = None
    batch: int = 8
    crop: int = 256
    val_fraction: float = 0.12
    seed: int = 0
    base_channels: int = 16
    lr: float = 1e-3
    threads: int = 2
    tolerance_m: float = 8.0
    topology_weight: float = 0.0

    #: fields a checkpoint must agree on to be resumed
    SHAPING = ("resolution_m", "batch", "crop", "val_fraction", "seed", "base_channels", "lr",
               "topology_weight")

    def check(self) -> None:
        """Refuse settings out of range."""
        if self.epochs is None and self.minutes is None:
            raise InvalidParameterError("give a number of epochs or a time budget in minutes")
        if self.epochs is not None and self.epochs < 1:
            raise InvalidParameterError(f"epochs must be at least 1, not {self.epochs}")
        if self.minutes is not None and not self.minutes > 0:
            raise InvalidParameterError(f"minutes must be positive, not {self.minutes}")
        if self.crop < MULTIPLE or self.crop % MULTIPLE:
            raise InvalidParameterError(f"crop {self.crop} is not a positive multiple of {MULTIPLE}")
        if self.batch < 1 or self.base_channels < 2 or not self.lr > 0 or self.threads < 1:
            raise InvalidParameterError("batch must be ≥ 1, base channels ≥ 2, lr > 0 and threads ≥ 1")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise InvalidParameterError(f"resolution {self.resolution_m} m is not a positive number")
        if not 0.0 <= self.val_fraction < 1.0:
            raise InvalidParameterError(f"validation fraction {self.val_fraction} is not in [0, 1)")
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0):
            raise InvalidParameterError(f"tolerance {self.tolerance_m} m is not a positive number")
        if not 0.0 <= self.topology_weight < 1.0:
            raise InvalidParameterError(f"topology weight {self.topology_weight} is not in [0, 1)")

    def shaping(self) -> dict[str, Any]:
        """The settings that a resumed run must share."""
        d = asdict(self)
        return {k: d[k] for k in self.SHAPING}


@dataclass
class TrainResult:
    """What a run gives: the best model (eval mode) and its figures."""

    model: RoadUNet
    threshold: float
    best_epoch: int
    validation: dict[str, Any]
    history: list[dict[str, Any]]
    epochs: int
    steps: int
    train_seconds: float
    parameters: int
    normalisation: dict[str, list[float]] = field(default_factory=dict)


# --------------------------------------------------------------------------- crops


def _window(arr: np.ndarray, top: int, left: int, side: int) -> np.ndarray:
    """``arr[top:top+side, left:left+side]``, zero outside the array."""
    out = np.zeros((side, side, *arr.shape[2:]), dtype=arr.dtype)
    h, w = arr.shape[:2]
    r0, c0 = max(top, 0), max(left, 0)
    r1, c1 = min(top + side, h), min(left + side, w)
    if r1 > r0 and c1 > c0:
        out[r0 - top:r1 - top, c0 - left:c1 - left] = arr[r0:r1, c0:c1]
    return out


class CropSampler:
    """Random training crops: tiles drawn by their valid area, crops centred on valid pixels."""

    def __init__(self, tiles: Sequence[Tile], crop: int) -> None:
        if not tiles:
            raise InvalidInputError("no training tiles")
        self.tiles = list(tiles)
        self.crop = crop
        counts = np.array([max(int(t.valid.sum()), 1) for t in self.tiles], dtype=float)
        self.p = counts / counts.sum()
        self.valid_px = int(counts.sum())
        # valid pixels on a 4-pixel lattice, as crop centres
        self.centres = [np.argwhere(t.valid[::4, ::4]) * 4 for t in self.tiles]

    def one(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One augmented crop: image ``3×C×C`` float32 in [0, 1], road and valid ``1×C×C``."""
        C = self.crop
        i = int(rng.choice(len(self.tiles), p=self.p))
        t = self.tiles[i]
        side = max(MULTIPLE, round(C * math.exp(rng.uniform(math.log(0.8), math.log(1.25)))))
        h, w = t.shape
        centres = self.centres[i]
        cy, cx = centres[rng.integers(len(centres))] if len(centres) else (h // 2, w // 2)
        cy, cx = cy + int(rng.integers(4)), cx + int(rng.integers(4))

        def corner(c: int, n: int) -> int:
            if n >= side:
                return int(np.clip(c - side // 2, 0, n - side))
            return -int(rng.integers(0, side - n + 1))

        top, left = corner(cy, h), corner(cx, w)
        img = _window(t.image, top, left, side)
        road: np.ndarray = _window(t.road, top, left, side).astype(np.float32)
        valid: np.ndarray = _window(t.valid, top, left, side).astype(np.uint8)
        if side != C:
            img = cv2.resize(img, (C, C), interpolation=cv2.INTER_AREA if side > C else cv2.INTER_LINEAR)
            road = cv2.resize(road, (C, C), interpolation=cv2.INTER_LINEAR)
            valid = cv2.resize(valid, (C, C), interpolation=cv2.INTER_NEAREST)
        road = (road >= 0.5).astype(np.float32)
        validf = valid.astype(np.float32)
        k = int(rng.integers(4))
        flip = bool(rng.integers(2))
        x = _photometric(img.astype(np.float32) / 255.0, validf > 0, rng)

        def geo(a: np.ndarray) -> np.ndarray:
            a = np.rot90(a, k, axes=(0, 1))
            return a[:, ::-1] if flip else a

        x, road, validf = geo(x), geo(road), geo(validf)
        return (np.ascontiguousarray(x.transpose(2, 0, 1)), np.ascontiguousarray(road[None]),
                np.ascontiguousarray(validf[None]))

    def batch(self, n: int, rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """A batch of `n` crops as tensors."""
        xs, ys, vs = zip(*(self.one(rng) for _ in range(n)), strict=True)
        return (torch.from_numpy(np.stack(xs)), torch.from_numpy(np.stack(ys)),
                torch.from_numpy(np.stack(vs)))


def _photometric(x: np.ndarray, valid: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Grey (10 %), gamma, per-channel gain, contrast and brightness jitter, blur, noise."""
    if rng.random() < 0.1:
        grey = x @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
        x = np.repeat(grey[:, :, None], 3, axis=2)
    x = np.power(x, np.float32(math.exp(rng.uniform(math.log(0.8), math.log(1.25)))))
    x = x * np.exp(rng.normal(0.0, 0.05, 3)).astype(np.float32)
    m = float(x[valid].mean()) if valid.any() else 0.5
    contrast = math.exp(rng.uniform(math.log(0.7), math.log(1.4)))
    x = (x - m) * np.float32(contrast) + np.float32(m + rng.uniform(-0.12, 0.12))
    if rng.random() < 0.15:
        x = cv2.GaussianBlur(x, (0, 0), float(rng.uniform(0.5, 1.2)))
    if rng.random() < 0.3:
        x = x + rng.normal(0.0, rng.uniform(0.005, 0.03), x.shape).astype(np.float32)
    x = np.clip(x, 0.0, 1.0)
    x[~valid] = 0.0
    return x.astype(np.float32)


def _normalisation(tiles: Sequence[Tile]) -> tuple[list[float], list[float]]:
    """Mean and std per channel of the training tiles' valid pixels (on [0, 1])."""
    s = np.zeros(3)
    s2 = np.zeros(3)
    n = 0
    for t in tiles:
        px = t.image[::2, ::2][t.valid[::2, ::2]].astype(np.float64) / 255.0
        s += px.sum(axis=0)
        s2 += (px ** 2).sum(axis=0)
        n += len(px)
    if n == 0:
        return [0.4] * 3, [0.2] * 3
    mean = s / n
    std = np.sqrt(np.maximum(s2 / n - mean ** 2, 1e-6))
    return [round(float(v), 5) for v in mean], [round(float(v), 5) for v in std]


# --------------------------------------------------------------------------- loss, prediction


#: Erosions of the soft skeleton: half the width, in pixels, of the widest road it thins.
SKELETON_ITERATIONS = 8


def _soft_skeleton(x: torch.Tensor, iterations: int = SKELETON_ITERATIONS) -> torch.Tensor:
    """Differentiable skeleton of an ``N×1×H×W`` map in [0, 1] (Shit et al., clDice, CVPR 2021).

    Soft erosion and dilation are min- and max-pooling over 3×3 pixels; what an opening
    removes at each erosion is the skeleton's part there. The paper's iteration, with each
    erosion shared by the opening and the next step (two poolings an iteration).
    """
    def erode(a: torch.Tensor) -> torch.Tensor:
        return -F.max_pool2d(-a, 3, 1, 1)

    eroded = erode(x)
    skel = F.relu(x - F.max_pool2d(eroded, 3, 1, 1))
    for _ in range(iterations):
        x, eroded = eroded, erode(eroded)
        delta = F.relu(x - F.max_pool2d(eroded, 3, 1, 1))
        skel = skel + F.relu(delta - skel * delta)
    return skel


def _cldice(p: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """1 − soft clDice of probability `p` and road `y` (both masked to the valid pixels).

    Topology precision: the share of the predicted skeleton inside the true roads;
    sensitivity: the share of the true skeleton inside the prediction. A break in a road
    costs sensitivity wherever it falls, however few pixels it is.
    """
    sp = _soft_skeleton(p)
    with torch.no_grad():
        sy = _soft_skeleton(y)
    precision = ((sp * y).sum() + 1.0) / (sp.sum() + 1.0)
    sensitivity = ((sy * p).sum() + 1.0) / (sy.sum() + 1.0)
    return 1.0 - 2.0 * precision * sensitivity / (precision + sensitivity)


def _loss(logits: torch.Tensor, road: torch.Tensor, valid: torch.Tensor,
          topology_weight: float = 0.0) -> torch.Tensor:
    """BCE over the valid pixels + soft Dice over the batch's valid pixels.

    With a `topology_weight` w > 0: (1 − w) × (BCE + Dice) + w × (1 − soft clDice).
    """
    bce = F.binary_cross_entropy_with_logits(logits, road, reduction="none")
    nvalid = valid.sum().clamp(min=1.0)
    bce = (bce * valid).sum() / nvalid
    p = torch.sigmoid(logits) * valid
    y = road * valid
    dice = 1.0 - (2.0 * (p * y).sum() + 1.0) / (p.sum() + y.sum() + 1.0)
    if topology_weight <= 0.0:
        return bce + dice
    return (1.0 - topology_weight) * (bce + dice) + topology_weight * _cldice(p, y)


def predict(model: RoadUNet, image: np.ndarray) -> np.ndarray:
    """Road probability ``(H, W)`` float32 of an ``(H, W, 3)`` uint8 image (padded to a multiple of 16)."""
    h, w = image.shape[:2]
    ph, pw = (-h) % MULTIPLE, (-w) % MULTIPLE
    x = image.astype(np.float32) / 255.0
    if ph or pw:
        x = np.pad(x, ((0, ph), (0, pw), (0, 0)), mode="reflect" if min(h, w) > max(ph, pw) else "edge")
    with torch.inference_mode():
        batch = torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)))[None]
        out = model(batch.contiguous(memory_format=torch.channels_last))
    return out[0, 0, :h, :w].numpy()


def _rank(counts: dict[float, Counts], th: float) -> tuple[float, float]:
    """Order of thresholds: best pixel F1, then nearest 0.5 (the first of equals wins in ``max``)."""
    return (counts[th].f1, -abs(th - 0.5))


@dataclass
class _ValTile:
    tile: Tile
    ref_skeleton: np.ndarray


def validate(model: RoadUNet, tiles: Sequence[Tile | _ValTile], *, tolerance_m: float = 8.0,
             thresholds: Sequence[float] = THRESHOLDS, centerline_at: Sequence[float] = (0.5,),
             ) -> dict[str, Any]:
    """Validation figures of `model` on `tiles`, overall and per source.

    Pixel scores at each of `thresholds`, the threshold with the best pixel F1, and centre-line
    scores at `centerline_at` within `tolerance_m` metres (micro averages over the tiles).
    """
    model.eval()
    vts = [t if isinstance(t, _ValTile) else _ValTile(t, skeleton(t.road)) for t in tiles]
    pix: dict[str, dict[float, Counts]] = {}
    cl: dict[str, dict[float, Counts]] = {}
    for vt in vts:
        t = vt.tile
        prob = predict(model, t.image)
        tol_px = tolerance_m / t.resolution_m
        for key in ("all", t.pair.source):
            pix.setdefault(key, {th: Counts() for th in thresholds})
            cl.setdefault(key, {th: Counts() for th in centerline_at})
        for th in thresholds:
            c = pixel_counts(prob, t.road, t.valid, th)
            pix["all"][th] += c
            pix[t.pair.source][th] += c
        for th in centerline_at:
            c = centerline_counts(prob, t.road, t.valid, threshold=th, tolerance_px=tol_px,
                                  reference_skeleton=vt.ref_skeleton)
            cl["all"][th] += c
            cl[t.pair.source][th] += c
    out: dict[str, Any] = {}
    for key in pix:
        best = max(thresholds, key=partial(_rank, pix[key]))
        out[key] = {
            "tiles": sum(1 for vt in vts if key in ("all", vt.tile.pair.source)),
            "pixel": {f"{th:.2f}": pix[key][th].as_dict() for th in thresholds},
            "best_threshold": best,
            "centerline": {f"{th:.2f}": cl[key][th].as_dict() for th in centerline_at},
        }
    return out


# --------------------------------------------------------------------------- the loop


def _save(path: Path, state: dict[str, Any]) -> None:
    """Write the checkpoint whole or not at all (a temporary file renamed over it)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        torch.save(state, tmp)
        os.replace(tmp, path)
    except BaseException:  # an interrupt or a full disk leaves the old checkpoint and no .tmp
        tmp.unlink(missing_ok=True)
        raise


def _lr_factor(progress: float) -> float:
    """Cosine from 1 to 0.05 over the run."""
    f = min(max(progress, 0.0), 1.0)
    return 0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * f))


def check_checkpoint(checkpoint_dir: str | os.PathLike[str] | None, config: TrainConfig, *,
                     resume: bool, overwrite: bool) -> dict[str, Any] | None:
    """The saved state to resume from (None to start afresh), after refusing a wrong start.

    Raises
    ------
    OutputExistsError
        ``checkpoint_dir/last.pt`` exists and neither `resume` nor `overwrite` is given.
    InvalidParameterError
        `resume` without a checkpoint folder.
    InvalidInputError
        The checkpoint cannot be read or was made with other shaping settings.
    """
    if checkpoint_dir is None:
        if resume:
            raise InvalidParameterError("--resume needs --checkpoint-dir")
        return None
    path = Path(checkpoint_dir) / CHECKPOINT
    if not path.exists():
        return None
    if not resume:
        if overwrite:
            return None
        raise OutputExistsError(f"{path} exists: use --resume to continue it or --overwrite "
                                "to start again")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
        saved = state["config"]
    except Exception as err:  # a truncated or foreign file: torch raises many kinds
        raise InvalidInputError(f"{path}: not a training checkpoint ({type(err).__name__})") from err
    if saved != config.shaping():
        diff = {k: v for k, v in saved.items() if config.shaping().get(k) != v}
        raise InvalidInputError(f"{path} was made with other settings ({diff}); "
                                "give the same ones or start again with --overwrite")
    return dict(state)


def train(train_tiles: Sequence[Tile], val_tiles: Sequence[Tile], config: TrainConfig, *,
          checkpoint_dir: str | os.PathLike[str] | None = None, resume: bool = False,
          overwrite: bool = False, progress: Progress | None = None, log: Log | None = None,
          ) -> TrainResult:
    """Train a :class:`RoadUNet` and return the epoch with the best validation pixel F1 (at 0.5).

    Parameters
    ----------
    train_tiles, val_tiles : sequence of Tile
        Loaded at the working resolution. Without validation tiles the last epoch is kept.
    config : TrainConfig
    checkpoint_dir : path, optional
        ``last.pt`` is written there after every epoch (model, optimiser, best weights, history).
    resume : bool
        Continue from ``checkpoint_dir/last.pt`` (its shaping settings must equal `config`'s);
        without one, start afresh.
    overwrite : bool
        Start afresh even though ``checkpoint_dir/last.pt`` exists.
    progress : callable, optional
        ``progress("epoch N", batches_done, batches)``.
    log : callable, optional
        One line per epoch.
    """
    config.check()
    torch.set_num_threads(config.threads)
    say = log or (lambda _m: None)
    state = check_checkpoint(checkpoint_dir, config, resume=resume, overwrite=overwrite)
    ckpt_path = Path(checkpoint_dir) / CHECKPOINT if checkpoint_dir is not None else None

    torch.manual_seed(config.seed)
    mean, std = _normalisation(train_tiles)
    # channels-last: the CPU convolutions run about twice as fast on it, with the same arithmetic
    model = RoadUNet(config.base_channels, mean, std)
    model = model.to(memory_format=torch.channels_last)  # type: ignore[call-overload]  # untyped in torch
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    sampler = CropSampler(train_tiles, config.crop)
    batches = max(1, math.ceil(sampler.valid_px / config.crop ** 2 / config.batch))
    vts = [_ValTile(t, skeleton(t.road)) for t in val_tiles]

    epoch, steps, elapsed = 0, 0, 0.0
    history: list[dict[str, Any]] = []
    best_score, best_epoch, best_state = -1.0, 0, None
    if state is not None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        epoch, steps, elapsed = state["epoch"], state["steps"], state["elapsed"]
        history, best_score, best_epoch = state["history"], state["best_score"], state["best_epoch"]
        best_state = state["best_model"]
        say(f"resumed {ckpt_path} after epoch {epoch} ({elapsed / 60:.1f} min)")
    elif resume:
        say(f"nothing to resume in {checkpoint_dir}: starting afresh")
    if ckpt_path is not None:
        ckpt_path.parent.mkdir(parents=True, exist_ok=True)

    budget = config.minutes * 60.0 if config.minutes is not None else math.inf

    def done() -> bool:
        return (config.epochs is not None and epoch >= config.epochs) or elapsed >= budget

    while not done():
        epoch += 1
        rng = np.random.default_rng([config.seed, epoch])
        model.train()
        t0 = time.perf_counter()
        losses: list[float] = []
        stage = f"epoch {epoch}" + (f"/{config.epochs}" if config.epochs else "")
        for b in range(batches):
            now = elapsed + time.perf_counter() - t0
            if now >= budget:
                break
            frac = now / budget if math.isfinite(budget) else 0.0
            if config.epochs is not None:
                frac = max(frac, (epoch - 1 + b / batches) / config.epochs)
            for g in opt.param_groups:
                g["lr"] = config.lr * _lr_factor(frac)
            x, y, v = sampler.batch(config.batch, rng)
            x = x.contiguous(memory_format=torch.channels_last)
            loss = _loss(model.logits(x), y, v, config.topology_weight)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            steps += 1
            losses.append(float(loss.detach()))
            if progress is not None:
                progress(stage, b + 1, batches)
        train_s = time.perf_counter() - t0
        elapsed += train_s
        tv = time.perf_counter()
        record: dict[str, Any] = {"epoch": epoch, "batches": len(losses), "steps": steps,
                                  "loss": round(float(np.mean(losses)), 5) if losses else None,
                                  "train_seconds": round(train_s, 1),
                                  "lr": round(opt.param_groups[0]["lr"], 7)}
        if vts:
            val = validate(model, vts, tolerance_m=config.tolerance_m)
            score = val["all"]["pixel"]["0.50"]["f1"]
            record["validation"] = val
            record["validation_seconds"] = round(time.perf_counter() - tv, 1)
        else:
            score = float(epoch)
        is_best = score > best_score
        if is_best:
            best_score, best_epoch = score, epoch
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        history.append(record)
        msg = f"{stage}: {len(losses)} batches, loss {record['loss']}"
        if vts:
            a = record["validation"]["all"]
            msg += (f", validation pixel F1 {a['pixel']['0.50']['f1']:.3f}, centre-line F1 "
                    f"{a['centerline']['0.50']['f1']:.3f}" + (" (best)" if is_best else ""))
        say(msg + f", {train_s:.0f} s (total {elapsed / 60:.1f} min)")
        if ckpt_path is not None:
            _save(ckpt_path, {
                "config": config.shaping(), "model": model.state_dict(), "optimizer": opt.state_dict(),
                "epoch": epoch, "steps": steps, "elapsed": elapsed, "history": history,
                "best_score": best_score, "best_epoch": best_epoch, "best_model": best_state,
                "normalisation": {"mean": mean, "std": std}})
        if not losses:
            break

    if best_state is not None:
        model.load_state_dict(best_state)
    model = model.to(memory_format=torch.contiguous_format).eval()
    if vts:
        rec = next((r for r in history if r["epoch"] == best_epoch), None)
        threshold = float(rec["validation"]["all"]["best_threshold"]) if rec else 0.5
        final = validate(model, vts, tolerance_m=config.tolerance_m, thresholds=sorted({0.5, threshold}),
                         centerline_at=sorted({0.5, threshold}))
    else:
        threshold, final = 0.5, {}
    return TrainResult(model=model, threshold=threshold, best_epoch=best_epoch, validation=final,
                       history=history, epochs=epoch, steps=steps, train_seconds=round(elapsed, 1),
                       parameters=count_parameters(model),
                       normalisation={"mean": mean, "std": std})
