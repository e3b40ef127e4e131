"""Which candidate to try next on the robot: Bayesian optimisation over a candidate set
with the simulated speeds as the prior mean (Cully et al. 2015, "Robots that can adapt
like animals", the Intelligent Trial and Error's M-BOA step).

The measured forward speed of candidate i is modelled as ``prior[i] + r(x_i)``, where
``x_i`` is its descriptor standardised over the set (each component minus its mean,
over its spread) and ``r`` a Gaussian process over the residuals (measured - simulated):
kernel ``s^2 * Matern(length_scale, nu=2.5) + White(noise^2)`` with fixed
hyperparameters (one to ten trials cannot fit them; Cully et al. fix them too), so the
fit is deterministic. The next trial is the untried candidate of highest upper
confidence bound ``mu + kappa * sd``; with no trial every sd is the same, so the first
is the highest prior. The trials stop once a measured speed reaches ``alpha`` (0.9) of
the highest predicted mean over all candidates.

No bus, no files: ``evogait.live.trials`` runs it on the robot; a benchmark can run it
against a simulated robot as the oracle:

    >>> prior = [0.10, 0.12, 0.08]                        # simulated speeds, m/s
    >>> descriptors = [(0.10, 0.0, 0.0), (0.12, 0.0, 1.0), (0.08, 0.01, -2.0)]
    >>> next_candidate(prior, descriptors, {})            # the highest prior first
    1
    >>> next_candidate(prior, descriptors, {1: 0.02})     # it walked 2 cm/s: far from 1
    2
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

ALPHA = 0.9
"""Stop once a measured speed reaches this fraction of the best predicted mean."""
KAPPA = 0.5
"""Weight of the sd in the upper confidence bound ``mu + kappa * sd``."""
LENGTH_SCALE = 1.0
"""Matern length scale in standardised descriptor units (one spread of the set)."""
SIGNAL_SD_M_S = 0.05
"""Prior sd of the residual (measured - simulated speed) in m/s: the reality gap."""
NOISE_SD_M_S = 0.01
"""sd of one measurement in m/s (the tape measure, a run's own variation)."""


@dataclass(frozen=True)
class ChoiceConfig:
    """The model and the rules of the choice (defaults: the module's constants)."""

    kappa: float = KAPPA
    """Weight of the sd in the upper confidence bound."""
    alpha: float = ALPHA
    """Stop once a measured speed reaches alpha x the best predicted mean."""
    length_scale: float = LENGTH_SCALE
    """Matern (nu = 2.5) length scale over the standardised descriptors."""
    signal_sd_m_s: float = SIGNAL_SD_M_S
    """Prior sd of the residual measured - simulated speed, m/s."""
    noise_sd_m_s: float = NOISE_SD_M_S
    """sd of the white-noise term (one measurement), m/s."""

    def __post_init__(self) -> None:
        for name in ("kappa", "alpha", "length_scale", "signal_sd_m_s", "noise_sd_m_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name} must be a number, got {value!r:.40}")
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        if not 0 < self.alpha <= 1:
            raise ValueError(f"alpha must be in (0, 1], got {self.alpha}")
        if self.length_scale <= 0 or self.signal_sd_m_s <= 0 or self.noise_sd_m_s <= 0:
            raise ValueError("length_scale, signal_sd_m_s and noise_sd_m_s must be > 0")

    def to_dict(self) -> dict[str, float]:
        """The fields, for a log."""
        return {
            "kappa": self.kappa,
            "alpha": self.alpha,
            "length_scale": self.length_scale,
            "signal_sd_m_s": self.signal_sd_m_s,
            "noise_sd_m_s": self.noise_sd_m_s,
        }


@dataclass(frozen=True)
class Choice:
    """The model after the trials so far and what it says to do next.

    Attributes:
      mean_m_s: (num_candidates,) predicted mean of a measured speed, m/s.
      sd_m_s: (num_candidates,) its sd (a measurement's: the white noise included), m/s.
      ucb_m_s: (num_candidates,) mean + kappa * sd.
      index: the next candidate to try, or None (stop).
      reason: why None: "reached" (the stop rule), "all_tried"; None while going on.
      best: the tried candidate of the highest measured speed, None before any trial.
    """

    mean_m_s: np.ndarray
    sd_m_s: np.ndarray
    ucb_m_s: np.ndarray
    index: int | None
    reason: str | None
    best: int | None


def _inputs(
    prior_speeds: Sequence[float], descriptors: Sequence[Sequence[float]], tried: Mapping
) -> tuple[np.ndarray, np.ndarray, dict[int, float]]:
    prior = np.asarray(prior_speeds, dtype=float)
    desc = np.asarray(descriptors, dtype=float)
    if prior.ndim != 1 or prior.size == 0:
        raise ValueError("prior_speeds must be a non-empty list of speeds")
    if desc.ndim != 2 or desc.shape[0] != prior.size or desc.shape[1] == 0:
        raise ValueError(
            f"descriptors must be {prior.size} rows of equal length, got shape {desc.shape}"
        )
    if not (np.isfinite(prior).all() and np.isfinite(desc).all()):
        raise ValueError("prior_speeds and descriptors must be finite")
    measured: dict[int, float] = {}
    for key, value in tried.items():
        index = int(key)
        if index != key or not 0 <= index < prior.size:
            raise ValueError(f"tried: {key!r} is not a candidate index 0..{prior.size - 1}")
        if not math.isfinite(value):
            raise ValueError(f"tried[{index}]: the measured speed must be finite, got {value}")
        measured[index] = float(value)
    return prior, desc, measured


def standardised(descriptors: Sequence[Sequence[float]]) -> np.ndarray:
    """Each descriptor component minus its mean over the set, over its spread (a
    component that does not vary is only centred).

    Args:
      descriptors: (num_candidates, num_components), any units.

    Returns:
      (num_candidates, num_components) float array.
    """
    desc = np.asarray(descriptors, dtype=float)
    spread = desc.std(axis=0)
    return (desc - desc.mean(axis=0)) / np.where(spread > 1e-12, spread, 1.0)


def predict(
    prior_speeds: Sequence[float],
    descriptors: Sequence[Sequence[float]],
    tried: Mapping[int, float],
    config: ChoiceConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The Gaussian process' prediction of every candidate's measured speed.

    Args:
      prior_speeds: (num_candidates,) simulated forward speeds, m/s (the prior mean).
      descriptors: (num_candidates, num_components) what closeness is measured by.
      tried: candidate index -> measured speed in m/s (a fall: its penalty speed).
      config: the model; None = the defaults.

    Returns:
      (mean, sd), each (num_candidates,) in m/s. With no trial: (prior, one sd for all).
    """
    cfg = config or ChoiceConfig()
    prior, desc, measured = _inputs(prior_speeds, descriptors, tried)
    if not measured:
        sd = math.sqrt(cfg.signal_sd_m_s**2 + cfg.noise_sd_m_s**2)
        return prior.copy(), np.full(prior.size, sd)
    # Imported here: scikit-learn takes a second or two to import, and the first trial
    # (no data: the prior) needs none of it.
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    x = standardised(desc)
    kernel = ConstantKernel(cfg.signal_sd_m_s**2, "fixed") * Matern(
        length_scale=cfg.length_scale, length_scale_bounds="fixed", nu=2.5
    ) + WhiteKernel(cfg.noise_sd_m_s**2, "fixed")
    # optimizer=None: the hyperparameters stay as given, no restarts, no randomness.
    # alpha=0: the white-noise term is the whole diagonal (and keeps it well conditioned).
    gp = GaussianProcessRegressor(kernel=kernel, alpha=0.0, optimizer=None, normalize_y=False)
    index = np.fromiter(measured, dtype=int)
    residual = np.array([measured[i] for i in index]) - prior[index]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sklearn's notes on fixed kernels
        gp.fit(x[index], residual)
        mean, sd = gp.predict(x, return_std=True)
    return prior + mean, np.asarray(sd, dtype=float)


def reached(tried: Mapping[int, float], mean_m_s: Sequence[float], alpha: float = ALPHA) -> bool:
    """Cully et al.'s stop rule: some measured speed is at least ``alpha`` times the
    highest predicted mean over all candidates.

    Args:
      tried: candidate index -> measured speed, m/s.
      mean_m_s: (num_candidates,) the predicted means after those trials.
      alpha: the fraction (0.9).

    Returns:
      True to stop (never before a trial). A tie at exactly ``alpha`` stops: the
      product is compared with a tolerance of 1e-12 m/s, below any measurement.
    """
    if not tried:
        return False
    return max(tried.values()) >= alpha * float(np.max(mean_m_s)) - 1e-12


def choose(
    prior_speeds: Sequence[float],
    descriptors: Sequence[Sequence[float]],
    tried: Mapping[int, float],
    config: ChoiceConfig | None = None,
) -> Choice:
    """The model after ``tried`` and the next candidate (or why there is none).

    Args:
      prior_speeds: (num_candidates,) simulated forward speeds, m/s.
      descriptors: (num_candidates, num_components) the candidates' descriptors.
      tried: candidate index -> measured speed in m/s.
      config: the model and rules; None = the defaults.

    Returns:
      A Choice; ties go to the lowest index.
    """
    cfg = config or ChoiceConfig()
    mean, sd = predict(prior_speeds, descriptors, tried, cfg)
    ucb = mean + cfg.kappa * sd
    best = max(tried, key=lambda i: (tried[i], -i)) if tried else None
    untried = [i for i in range(mean.size) if i not in tried]
    if reached(tried, mean, cfg.alpha):
        return Choice(mean, sd, ucb, None, "reached", best)
    if not untried:
        return Choice(mean, sd, ucb, None, "all_tried", best)
    index = max(untried, key=lambda i: (ucb[i], -i))
    return Choice(mean, sd, ucb, int(index), None, best)


def next_candidate(
    prior_speeds: Sequence[float],
    descriptors: Sequence[Sequence[float]],
    tried: Mapping[int, float],
    config: ChoiceConfig | None = None,
) -> int | None:
    """The index of the next candidate to try, or None once the stop rule holds or
    every candidate has been tried (``choose`` says which).

    Args:
      prior_speeds: (num_candidates,) simulated forward speeds, m/s.
      descriptors: (num_candidates, num_components) the candidates' descriptors.
      tried: candidate index -> measured speed in m/s.
      config: the model and rules; None = the defaults.

    Returns:
      A candidate index not in ``tried``, or None.
    """
    return choose(prior_speeds, descriptors, tried, config).index
