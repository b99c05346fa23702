"""The WAN link-state classifier: a small numpy MLP on the 15 wireless features, trained with Adam.

Input: W(p) = 5 estimated paths x (SNR [dB], AoA [deg], AoD [deg]), NaN where invalid. The 15
numbers are encoded without adding information (:func:`encode`): per path a validity flag, the
SNR (scaled, 0 when invalid), cos / sin of AoA and AoD, and the cosine of AoA - AoD - 180 deg (1
for a direct path, whose arrival and departure azimuths are opposite) -> 5 x 7 = 35 inputs.
Output: softmax over the 4 link states (0 LOS, 1 first-order NLOS, 2 higher-order NLOS,
3 outage). Training is deterministic for a given seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MalformedFileError
from .scene import WirelessScene

N_CLASSES = 4
SNR_SCALE_DB = 20.0


def encode(w: np.ndarray) -> np.ndarray:
    """(..., 5, 3) wireless measurements -> (..., 35) float32 features (see module docstring)."""
    w = np.asarray(w, np.float64)
    snr, aoa, aod = w[..., 0], np.radians(w[..., 1]), np.radians(w[..., 2])
    valid = np.isfinite(snr) & np.isfinite(aoa) & np.isfinite(aod)
    z = lambda x: np.where(valid, x, 0.0)  # noqa: E731
    feats = [
        valid.astype(np.float64),
        z(snr / SNR_SCALE_DB),
        z(np.cos(aoa)),
        z(np.sin(aoa)),
        z(np.cos(aod)),
        z(np.sin(aod)),
        z(np.cos(aoa - aod - np.pi)),
    ]
    return np.stack(feats, axis=-1).reshape(*w.shape[:-2], -1).astype(np.float32)


@dataclass
class LinkStateMLP:
    """Two hidden ReLU layers; ``weights`` = [W1, b1, W2, b2, W3, b3]; inputs standardised by
    ``mean`` / ``std``."""

    weights: list
    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def init(cls, n_in: int, hidden: int = 64, seed: int = 0) -> LinkStateMLP:
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x4D4C50]))
        sizes = [n_in, hidden, hidden, N_CLASSES]
        w = []
        for a, b in zip(sizes[:-1], sizes[1:], strict=True):
            w += [rng.normal(0, np.sqrt(2.0 / a), (a, b)), np.zeros(b)]
        return cls(w, np.zeros(n_in), np.ones(n_in))

    def _forward(self, x: np.ndarray):
        W1, b1, W2, b2, W3, b3 = self.weights
        x = (x - self.mean) / self.std
        h1 = np.maximum(x @ W1 + b1, 0)
        h2 = np.maximum(h1 @ W2 + b2, 0)
        return x, h1, h2, h2 @ W3 + b3

    def logits(self, features: np.ndarray) -> np.ndarray:
        return self._forward(np.asarray(features, np.float64))[-1]

    def predict(self, w: np.ndarray) -> np.ndarray:
        """Link-state estimate (...,) int64 of raw measurements ``w (..., 5, 3)``."""
        f = encode(w)
        return np.argmax(self.logits(f.reshape(-1, f.shape[-1])), axis=1).reshape(f.shape[:-1])

    def fit(
        self,
        x: np.ndarray,
        y: np.ndarray,
        epochs: int = 30,
        batch: int = 256,
        lr: float = 3e-3,
        weight_decay: float = 1e-4,
        seed: int = 0,
    ) -> list[float]:
        """Adam on class-balanced cross-entropy; returns the mean loss per epoch."""
        x = np.asarray(x, np.float64)
        y = np.asarray(y, np.int64)
        self.mean = x.mean(axis=0)
        self.std = x.std(axis=0) + 1e-6
        counts = np.bincount(y, minlength=N_CLASSES).astype(np.float64)
        cw = np.where(counts > 0, counts.sum() / np.maximum(counts, 1) / N_CLASSES, 0.0)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0xADA]))
        m = [np.zeros_like(p) for p in self.weights]
        v = [np.zeros_like(p) for p in self.weights]
        b1, b2, eps, t = 0.9, 0.999, 1e-8, 0
        history = []
        for _ in range(epochs):
            order = rng.permutation(len(x))
            total = 0.0
            for s in range(0, len(x), batch):
                idx = order[s : s + batch]
                xb, h1, h2, z = self._forward(x[idx])
                z = z - z.max(axis=1, keepdims=True)
                p = np.exp(z)
                p /= p.sum(axis=1, keepdims=True)
                wgt = cw[y[idx]]
                total += float(-(wgt * np.log(p[np.arange(len(idx)), y[idx]] + 1e-12)).sum())
                g = p.copy()
                g[np.arange(len(idx)), y[idx]] -= 1.0
                g *= wgt[:, None] / len(idx)
                W1, _, W2, _, W3, _ = self.weights
                gW3, gb3 = h2.T @ g, g.sum(0)
                d2 = (g @ W3.T) * (h2 > 0)
                gW2, gb2 = h1.T @ d2, d2.sum(0)
                d1 = (d2 @ W2.T) * (h1 > 0)
                gW1, gb1 = xb.T @ d1, d1.sum(0)
                grads = [gW1, gb1, gW2, gb2, gW3, gb3]
                t += 1
                for i, (prm, gr) in enumerate(zip(self.weights, grads, strict=True)):
                    if i % 2 == 0:
                        gr = gr + weight_decay * prm
                    m[i] = b1 * m[i] + (1 - b1) * gr
                    v[i] = b2 * v[i] + (1 - b2) * gr * gr
                    mh, vh = m[i] / (1 - b1**t), v[i] / (1 - b2**t)
                    prm -= lr * mh / (np.sqrt(vh) + eps)
            history.append(total / len(x))
        return history

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        np.savez(
            path, mean=self.mean, std=self.std, **{f"w{i}": w for i, w in enumerate(self.weights)}
        )
        return path

    @classmethod
    def load(cls, path: str | Path) -> LinkStateMLP:
        try:
            with np.load(path) as z:
                weights = [z[f"w{i}"] for i in range(6)]
                return cls(weights, z["mean"], z["std"])
        except (OSError, KeyError, ValueError) as exc:
            raise MalformedFileError(f"{path}: not a link-state classifier file ({exc})") from exc


def training_set(
    scenes: list[WirelessScene], max_per_scene: int = 20_000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(features (N, 35), link_state (N,)) from every (tx, rx) link of ``scenes``, subsampled to
    at most ``max_per_scene`` links per scene (seeded)."""
    xs, ys = [], []
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x75E7]))
    for sc in scenes:
        w = np.stack([sc.est_snr_db, sc.est_aoa_az_deg, sc.est_aod_az_deg], axis=-1)
        w = w.reshape(-1, w.shape[2], 3)
        y = sc.link_state.reshape(-1).astype(np.int64)
        keep = y >= 0
        idx = np.flatnonzero(keep)
        if idx.size > max_per_scene:
            idx = np.sort(rng.choice(idx, max_per_scene, replace=False))
        xs.append(encode(w[idx]))
        ys.append(y[idx])
    return np.concatenate(xs), np.concatenate(ys)


def confusion_matrix(y_true: np.ndarray, y_pred: np.ndarray, n: int = N_CLASSES) -> np.ndarray:
    """(n, n) int64 counts: rows true class, columns predicted class."""
    cm = np.zeros((n, n), np.int64)
    np.add.at(cm, (np.asarray(y_true, np.int64), np.asarray(y_pred, np.int64)), 1)
    return cm


def train_classifier(
    scenes: list[WirelessScene],
    seed: int = 0,
    epochs: int = 30,
    hidden: int = 64,
    holdout: float = 0.2,
):
    """Train on ``scenes`` with a seeded hold-out split; returns (model, confusion matrix of the
    hold-out set, accuracy of the hold-out set)."""
    x, y = training_set(scenes, seed=seed)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5917]))
    order = rng.permutation(len(x))
    n_test = int(round(holdout * len(x)))
    te, tr = order[:n_test], order[n_test:]
    model = LinkStateMLP.init(x.shape[1], hidden, seed)
    model.fit(x[tr], y[tr], epochs=epochs, seed=seed)
    pred = np.argmax(model.logits(x[te]), axis=1)
    cm = confusion_matrix(y[te], pred)
    acc = float(np.trace(cm) / max(cm.sum(), 1))
    return model, cm, acc
