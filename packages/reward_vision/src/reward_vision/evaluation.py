"""Evaluating an ensemble on labelled images: rates, logit and feature statistics, robustness.

``evaluate`` reports, for each model and for the ensemble (reward rule: every model's logit above
the threshold): accuracy, false-positive rate (FP / not-inserted images) and false-negative rate
(FN / inserted images); the mean and std of each model's logit per class (the soft targets bound
them; see losses.soft_target_cross_entropy); the mean (8) and covariance (8x8) of model 0's
features; and, with ``perturbations=True``, the ensemble's rates under fixed lighting and colour
changes of the whole scene (gamma transforms, see ``PERTURBATIONS``).

``linear_probe`` fits a least-squares linear map from features to a target (e.g. the socket pan)
and reports R^2 on held-out rows: the paper's claim that detector features serve for control.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from .data import LabelledImages
from .ensemble import RewardEnsemble
from .noise import colour_gamma, luminance_gamma

# name -> (luminance gamma, per-channel colour gamma); gamma > 1 darkens.
PERTURBATIONS: dict[str, tuple[float, tuple[float, float, float]]] = {
    "darker (gamma 1.6)": (1.6, (1.0, 1.0, 1.0)),
    "brighter (gamma 0.6)": (0.6, (1.0, 1.0, 1.0)),
    "colour shift (gamma 1.25/1/0.8)": (1.0, (1.25, 1.0, 0.8)),
}


def perturb(images: np.ndarray, lum: float, colour: tuple[float, float, float]) -> np.ndarray:
    """Apply a fixed luminance and colour gamma to (B, H, W, 3) uint8 images."""
    x = torch.from_numpy(images).permute(0, 3, 1, 2).float() / 255.0
    b = x.shape[0]
    x = luminance_gamma(x, gamma=torch.full((b,), lum))
    x = colour_gamma(x, gamma=torch.tensor(colour).expand(b, 3))
    return (x * 255.0).round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).numpy()


def rates(predicted: np.ndarray, labels: np.ndarray) -> dict[str, float | int]:
    """Accuracy, false-positive and false-negative rates of boolean predictions."""
    predicted, labels = predicted.astype(bool), labels.astype(bool)
    n_pos, n_neg = int(labels.sum()), int((~labels).sum())
    fp = int((predicted & ~labels).sum())
    fn = int((~predicted & labels).sum())
    return {
        "accuracy": float((predicted == labels).mean()) if len(labels) else float("nan"),
        "false_positive_rate": fp / n_neg if n_neg else float("nan"),
        "false_negative_rate": fn / n_pos if n_pos else float("nan"),
        "false_positives": fp,
        "false_negatives": fn,
        "n_inserted": n_pos,
        "n_not_inserted": n_neg,
    }


def predict_all(
    ensemble: RewardEnsemble, images: np.ndarray, batch_size: int = 256
) -> tuple[np.ndarray, np.ndarray]:
    """Features (N, 8) and logits (N, M) in batches."""
    feats, logits = [], []
    for i in range(0, len(images), batch_size):
        p = ensemble.predict(images[i : i + batch_size])
        feats.append(p.features)
        logits.append(p.logits)
    return np.concatenate(feats), np.concatenate(logits)


def evaluate(
    ensemble: RewardEnsemble,
    data: LabelledImages,
    perturbations: bool = True,
    batch_size: int = 256,
) -> dict[str, Any]:
    """All the figures above, as a JSON-serialisable dict."""
    feats, logits = predict_all(ensemble, data.images, batch_size)
    thr = ensemble.threshold_logit
    y = data.inserted
    out: dict[str, Any] = {"n_images": len(y), "n_episodes": len(data.episode_ids)}
    models = []
    for m in range(logits.shape[1]):
        lg = logits[:, m]
        stats = rates(lg > thr, y)
        stats["logit_inserted_mean"] = float(lg[y].mean()) if y.any() else float("nan")
        stats["logit_inserted_std"] = float(lg[y].std()) if y.any() else float("nan")
        stats["logit_not_inserted_mean"] = float(lg[~y].mean()) if (~y).any() else float("nan")
        stats["logit_not_inserted_std"] = float(lg[~y].std()) if (~y).any() else float("nan")
        models.append(stats)
    out["models"] = models
    out["ensemble"] = rates((logits > thr).all(1), y)
    out["feature_mean"] = feats.mean(0).tolist()
    out["feature_covariance"] = np.cov(feats, rowvar=False).tolist()
    out["feature_second_moment_minus_identity_norm"] = float(
        np.linalg.norm(feats.T @ feats / len(feats) - np.eye(feats.shape[1]))
    )
    if perturbations:
        out["perturbed"] = {}
        for name, (lum, colour) in PERTURBATIONS.items():
            _, lg = predict_all(ensemble, perturb(data.images, lum, colour), batch_size)
            out["perturbed"][name] = {
                "ensemble": rates((lg > thr).all(1), y),
                "models": [rates(lg[:, m] > thr, y) for m in range(lg.shape[1])],
            }
    return out


def linear_probe(
    features: np.ndarray, target: np.ndarray, train: np.ndarray, ridge: float = 1e-3
) -> dict[str, float]:
    """Fit target ~ W features + b on rows ``train`` (bool mask), report R^2 on the others.

    Chance level is R^2 = 0 (predicting the training mean).
    """
    x = np.concatenate([features, np.ones((len(features), 1))], axis=1).astype(np.float64)
    t = target.astype(np.float64)
    xt, tt = x[train], t[train]
    w = np.linalg.solve(xt.T @ xt + ridge * np.eye(x.shape[1]), xt.T @ tt)
    pred = x[~train] @ w
    resid = t[~train] - pred
    base = t[~train] - tt.mean()
    return {
        "r2": float(1.0 - (resid**2).sum() / (base**2).sum()),
        "rmse": float(np.sqrt((resid**2).mean())),
        "chance_rmse": float(np.sqrt((base**2).mean())),
        "n_train": int(train.sum()),
        "n_test": int((~train).sum()),
    }
