"""How close learned weights are to the truth, and how well they make the robot behave."""

from __future__ import annotations

import numpy as np


def normalised(weights: np.ndarray) -> np.ndarray:
    """``weights / ‖weights‖``; a zero vector is returned as it is (as the authors' code does).

    Scaled by the largest magnitude first, so weights near the float limit (whose squares
    overflow) still give their direction; non-finite weights give NaN.
    """
    weights = np.asarray(weights, dtype=float)
    scale = np.max(np.abs(weights), initial=0.0)
    if not np.isfinite(scale):
        return np.full_like(weights, np.nan)
    if scale == 0:
        return weights
    norm = np.linalg.norm(weights)
    if np.isfinite(norm) and norm > 0:
        return weights / norm
    scaled = weights / scale  # the squares overflowed (or underflowed to 0)
    return scaled / np.linalg.norm(scaled)


#: Directions this close to θ*'s (per component, unit vectors) are θ*'s up to float rounding.
SAME_DIRECTION_ATOL = 1e-12


def at_truth_scale(weights: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``weights``' direction at θ*'s length, ``θ̂/‖θ̂‖·‖θ*‖``: what the learner wants, on the
    scale the planner was tuned for, so a replay measures the direction and not the size.

    A direction equal to θ*'s up to float rounding gives θ* itself, so every positive multiple
    of θ* replays exactly as θ* does; zero weights stay zero.
    """
    truth = np.asarray(truth, dtype=float)
    direction = normalised(weights)
    if np.allclose(direction, normalised(truth), rtol=0.0, atol=SAME_DIRECTION_ATOL):
        return truth.copy()
    return direction * np.linalg.norm(truth)


def nmse(weights: np.ndarray, truth: np.ndarray) -> float:
    """Σ_i (θ̂_i/‖θ̂‖ − θ*_i/‖θ*‖)²: the sum form the paper's tables report."""
    return float(np.sum((normalised(weights) - normalised(truth)) ** 2))


def nmse_mean(weights: np.ndarray, truth: np.ndarray) -> float:
    """The same divided by the number of features, as the paper's text defines NMSE."""
    return nmse(weights, truth) / len(np.asarray(truth))


def weight_errors(weights: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """θ̂_i/‖θ̂‖ − θ*_i/‖θ*‖ per feature: signed, and their squares sum to :func:`nmse`."""
    return normalised(weights) - normalised(truth)


def sign_flips(weights: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Indices of the features whose learned weight points opposite to the truth
    (θ̂_i·θ*_i < 0; a zero on either side is no flip)."""
    signs = np.sign(np.asarray(weights, dtype=float)) * np.sign(np.asarray(truth, dtype=float))
    return np.flatnonzero(signs < 0)


def update_sign_flips(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Indices of the features whose weight one update turned to the opposite sign (a weight
    that was or becomes zero is no flip)."""
    signs = np.sign(np.asarray(before, dtype=float)) * np.sign(np.asarray(after, dtype=float))
    return np.flatnonzero(signs < 0)


def episode_return(truth: np.ndarray, features: np.ndarray) -> float:
    """θ*·ΣΦ: the true reward of an episode, its per-step features summed over every step."""
    return float(np.asarray(truth, dtype=float) @ np.sum(features, axis=0))


def regret(truth: np.ndarray, oracle_features: np.ndarray, learner_features: np.ndarray) -> float:
    """θ*·ΣΦ(oracle) − θ*·ΣΦ(learner), the per-step features summed over the whole episode."""
    return episode_return(truth, oracle_features) - episode_return(truth, learner_features)
