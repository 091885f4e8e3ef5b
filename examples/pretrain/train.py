"""Training one learned arm: Adam on its objective (objectives.py), validated every `eval_every` steps by
the mean validation AJ of the head, stopped when that has not improved for `patience` validations (or at
max_steps); the best validated weights are kept. Returns the encoder and its curves."""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np
import torch

from examples.pretrain import objectives as ob
from examples.pretrain.evaluate import val_aj
from examples.pretrain.model import Encoder


@dataclass(frozen=True)
class TrainConfig:
    objective: str  # supervised | crw | warp
    seed: int
    lr: float = 1e-3
    batch: int = 4
    max_steps: int = 1200
    eval_every: int = 100
    patience: int = 3
    device: str = "cpu"


def init_encoder(seed: int) -> Encoder:
    torch.manual_seed(seed)
    return Encoder()


def train(cfg: TrainConfig, train_data, val, log=print) -> tuple[Encoder, dict]:
    """train_data: labelled videos (supervised) or left-view frame arrays [T, H, W, 3] (crw, warp); val:
    labelled validation videos. Returns (best encoder, curves {step, train_loss, val_aj, seconds})."""
    if cfg.objective not in ("supervised", "crw", "warp"):
        raise ValueError(f"unknown objective {cfg.objective!r}")
    net = init_encoder(cfg.seed).to(cfg.device)
    rng = np.random.default_rng(cfg.seed + 7919)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    curves = {"step": [], "train_loss": [], "val_aj": [], "seconds": []}
    t0 = time.perf_counter()

    def validate(step: int, losses: list[float]) -> float:
        net.eval()
        aj = val_aj(net, val, device=cfg.device)
        net.train()
        curves["step"].append(step)
        curves["train_loss"].append(float(np.mean(losses)) if losses else None)
        curves["val_aj"].append(aj)
        curves["seconds"].append(round(time.perf_counter() - t0, 1))
        if log:
            loss = f"{curves['train_loss'][-1]:.4f}" if losses else "- (before training)"
            log(f"  {cfg.objective} seed {cfg.seed} step {step}: train loss {loss}, val AJ {aj:.4f}")
        return aj

    best_aj = validate(0, [])
    best_state, best_step, since = copy.deepcopy(net.state_dict()), 0, 0
    losses: list[float] = []
    net.train()
    for step in range(1, cfg.max_steps + 1):
        if cfg.objective == "supervised":
            loss = ob.supervised_loss(net, ob.supervised_batch(train_data, rng, cfg.batch), rng)
        elif cfg.objective == "warp":
            loss = ob.supervised_loss(net, ob.warp_batch(train_data, rng, cfg.batch), rng)
        else:
            loss = ob.crw_loss(net, ob.crw_batch(train_data, rng, cfg.batch).to(cfg.device), rng)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
        if step % cfg.eval_every == 0:
            aj = validate(step, losses)
            losses = []
            if aj > best_aj:
                best_aj, best_state, best_step, since = aj, copy.deepcopy(net.state_dict()), step, 0
            else:
                since += 1
                if since >= cfg.patience:
                    break
    net.load_state_dict(best_state)
    curves.update(best_step=best_step, best_val_aj=best_aj)
    return net.eval(), curves
