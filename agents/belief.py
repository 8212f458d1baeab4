"""A belief over each pedestrian's behaviour, updated every step from observed motion.

Three hypotheses per pedestrian (IMM-style, Blom & Bar-Shalom 1988, with one
velocity prediction per hypothesis instead of a full Kalman filter each):

* ``interactive``: the pedestrian reacts to the vehicle as the controller's own
  model says (sigmoid-of-TTC for the explicit MPC, social force for the implicit
  one); the caller supplies that model's predicted velocity for the next step;
* ``non-reactive``: the pedestrian keeps its velocity (constant velocity);
* ``waiting``: the pedestrian stops before the road and stays: walking towards
  the road, it decelerates uniformly to stand at the stop line (``stop_line``
  from the road's centreline); at or past it, its velocity relaxes to zero with the
  time constant ``stop_time``.

Each step: mix the belief towards the cue prior (the Markov switch of an IMM
filter, rate ``switch_rate``), multiply by each hypothesis' Gaussian likelihood
of the observed velocity (process noise of the hypothesis plus the observation
noise of both the previous and the current observation; with ``velocity_filter``
each hypothesis instead predicts from its own Kalman estimate of the velocity,
whose variance replaces the previous observation's noise), cap the per-step
log-likelihood gap (one outlier cannot decide) and keep every hypothesis above
``floor`` (none dies, so a pedestrian who changes behaviour is picked up again).
Signalled intention and decision enter only the cue prior: motion evidence of a
few steps outweighs them. Pure numpy; one object per episode and vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from negotiation.levels.table import BELIEF_HYPOTHESES
from negotiation.validation import require_in_range, require_positive

HYPOTHESES: tuple[str, ...] = BELIEF_HYPOTHESES  # the column order the vehicle sends
INTERACTIVE, NON_REACTIVE, WAITING = range(3)
_H = len(HYPOTHESES)
_DECISION_CROSS, _DECISION_WAIT = 1, 2  # PedestrianDecision.CROSS / WAIT


@dataclass(frozen=True, slots=True)
class BeliefParams:
    """Noise model, floor and prior cues of the behaviour belief."""

    floor: float = 0.02  # [-] no hypothesis falls below this probability
    switch_rate: float = 0.01  # [-] per step: share of the belief mixed towards the cue prior
    # [m/s] assumed std of each observed velocity component: the sensor's noise (the
    # controller sets it from the scenario's ObservationNoise), at least this floor
    observation_std: float = 0.02
    # [m/s] per-step model error, the same for every hypothesis: with different ones the
    # sharpest would win whenever all predictions agree (a standing pedestrian)
    process_std: float = 0.03
    stop_time: float = 0.5  # [s] waiting: velocity relaxes to 0 with this time constant
    max_log_ratio: float = 4.0  # [-] per-step cap on a hypothesis' log-likelihood deficit
    # [-] cue prior: base weights of (interactive, non-reactive, waiting) ...
    prior_interactive: float = 0.4
    prior_non_reactive: float = 0.3
    prior_waiting: float = 0.3
    # [-] ... plus this much moved from waiting to interactive by intention 1 (and back by 0),
    # and again by a CROSS (WAIT) decision: cues, never evidence
    cue_weight: float = 0.2
    # each hypothesis predicts from its own Kalman-filtered velocity (the observed one
    # corrected by the hypothesis' prediction, gain from process_std and observation_std)
    # instead of the last observation: a slow deceleration (0.05 m/s per step, below the
    # noise of one velocity difference) adds up in the constant-velocity filter's lag
    # instead of drowning in each step's noise. False: predict from the last observation
    velocity_filter: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.velocity_filter, bool):
            raise ValueError(
                f"BeliefParams.velocity_filter must be a bool, got {self.velocity_filter!r}"
            )
        require_in_range("BeliefParams.floor", self.floor, 0.0, 0.3, "-")
        require_in_range("BeliefParams.switch_rate", self.switch_rate, 0.0, 1.0, "-")
        for name in ("observation_std", "process_std", "stop_time", "max_log_ratio"):
            require_positive(f"BeliefParams.{name}", getattr(self, name), "m/s, s or -")
        for name in ("prior_interactive", "prior_non_reactive", "prior_waiting"):
            require_in_range(f"BeliefParams.{name}", getattr(self, name), 0.0, 1.0, "-")
        total = self.prior_interactive + self.prior_non_reactive + self.prior_waiting
        if not math.isclose(total, 1.0, abs_tol=1e-9):
            raise ValueError(f"BeliefParams priors must sum to 1, got {total!r}")
        smallest = min(self.prior_interactive, self.prior_waiting)
        require_in_range("BeliefParams.cue_weight", self.cue_weight, 0.0, smallest, "-")


class PedestrianBelief:
    """Probabilities ``(N, 3)`` over :data:`HYPOTHESES` for N pedestrians."""

    def __init__(
        self, n_pedestrians: int, dt: float, params: BeliefParams | None = None,
        stop_line: float = 2.0,
    ) -> None:
        """Belief for ``n_pedestrians``, updated every ``dt`` [s].

        ``stop_line`` [m]: distance from the road's centreline (y = 0) at which a waiting
        pedestrian stands.
        """
        if isinstance(n_pedestrians, bool) or not isinstance(n_pedestrians, int) or (
            n_pedestrians < 0
        ):
            raise ValueError(f"n_pedestrians must be an integer >= 0, got {n_pedestrians!r}")
        require_positive("PedestrianBelief.dt", dt, "s")
        require_positive("PedestrianBelief.stop_line", stop_line, "m")
        self.stop_line = stop_line
        self.params = params or BeliefParams()
        self.dt = dt
        self.n = n_pedestrians
        self._p = np.zeros((n_pedestrians, _H))
        self._observed = False  # an observation since the last reset
        # (N, H, 2) [m/s] each hypothesis' velocity estimate and its variance [m^2/s^2]
        # per component (the same for every hypothesis: it does not depend on the data)
        self._estimate = np.zeros((n_pedestrians, _H, 2))
        self._variance = 0.0
        self._waiting = np.zeros((n_pedestrians, 2))
        self._interactive: NDArray[np.float64] | None = None

    def reset(self) -> None:
        """Forget everything (start of an episode)."""
        self._observed = False
        self._interactive = None

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """Read-only ``(N, 3)`` belief; rows sum to 1 (uniform prior before the first update)."""
        out = self._p.copy() if self._observed else np.full((self.n, _H), 1.0 / _H)
        out.setflags(write=False)
        return out

    def prior(
        self, intention: NDArray[np.float64], decision: NDArray[np.int64] | None = None
    ) -> NDArray[np.float64]:
        """Cue prior ``(N, 3)`` from the signalled intention and (optional) decision."""
        b = self.params
        shift = b.cue_weight * (2.0 * np.clip(np.asarray(intention, dtype=float), 0.0, 1.0) - 1.0)
        if decision is not None:
            d = np.asarray(decision)
            shift = shift + b.cue_weight * ((d == _DECISION_CROSS).astype(float)
                                            - (d == _DECISION_WAIT).astype(float))
        out = np.empty((self.n, _H))
        out[:, INTERACTIVE] = b.prior_interactive + shift / 2.0
        out[:, NON_REACTIVE] = b.prior_non_reactive
        out[:, WAITING] = b.prior_waiting - shift / 2.0
        return out

    def update(
        self,
        positions: NDArray[np.float64],
        velocities: NDArray[np.float64],
        intention: NDArray[np.float64],
        interactive_next: NDArray[np.float64] | None = None,
        decision: NDArray[np.int64] | None = None,
    ) -> NDArray[np.float64]:
        """Take one observation and return the updated ``(N, 3)`` belief.

        Args:
            positions: ``(N, 2)`` observed pedestrian positions now [m], ``y`` measured
                from the road's centreline (``RoadFrame.to_road``: the vehicle's path
                when it drives on the centreline).
            velocities: ``(N, 2)`` observed pedestrian velocities now [m/s].
            intention: ``(N,)`` signalled intention in [0, 1] (cue prior).
            interactive_next: ``(N, 2)`` the interactive model's velocity prediction for
                the *next* step [m/s], kept until the next update; ``None``: the
                interactive hypothesis predicts constant velocity (no evidence).
            decision: ``(N,)`` signalled decision codes (cue prior), optional.
        """
        v = np.asarray(velocities, dtype=float)
        if v.shape != (self.n, 2) or not np.all(np.isfinite(v)):
            raise ValueError(f"velocities must be finite with shape ({self.n}, 2), got {v!r}")
        y = np.asarray(positions, dtype=float)
        if y.shape != (self.n, 2) or not np.all(np.isfinite(y)):
            raise ValueError(f"positions must be finite with shape ({self.n}, 2), got {y!r}")
        prior = self.prior(intention, decision)
        if not self._observed:
            self._p = prior
            self._estimate[:] = v[:, None, :]
            self._variance = self.params.observation_std**2
        else:
            self._p = self._posterior(v, prior)
        self._observed = True
        self._waiting = self._stopping(y[:, 1], self._estimate[:, WAITING])
        if interactive_next is None:
            self._interactive = None
        else:
            nxt = np.asarray(interactive_next, dtype=float)
            if nxt.shape != (self.n, 2) or not np.all(np.isfinite(nxt)):
                raise ValueError(
                    f"interactive_next must be finite with shape ({self.n}, 2), got {nxt!r}"
                )
            self._interactive = nxt.copy()
        return self.probabilities

    def _posterior(self, v: NDArray[np.float64], prior: NDArray[np.float64]) -> NDArray[np.float64]:
        b = self.params
        assert self._observed
        predictions = np.empty((self.n, _H, 2))
        predictions[:, NON_REACTIVE] = self._estimate[:, NON_REACTIVE]
        predictions[:, WAITING] = self._waiting
        predictions[:, INTERACTIVE] = (
            self._estimate[:, INTERACTIVE] if self._interactive is None else self._interactive
        )
        obs_var = b.observation_std**2
        if b.velocity_filter:
            predicted_var = self._variance + b.process_std**2
            var = predicted_var + obs_var  # innovation variance
            gain = predicted_var / var
            self._estimate = predictions + gain * (v[:, None, :] - predictions)
            self._variance = (1.0 - gain) * predicted_var
        else:
            var = b.process_std**2 + 2.0 * obs_var  # previous and current are noisy
            self._estimate[:] = v[:, None, :]
        residual = np.sum((v[:, None, :] - predictions) ** 2, axis=2)  # (N, H) [m^2/s^2]
        log_lik = -0.5 * residual / var
        log_lik -= log_lik.max(axis=1, keepdims=True)
        log_lik = np.maximum(log_lik, -b.max_log_ratio)
        mixed = (1.0 - b.switch_rate) * self._p + b.switch_rate * prior
        post = mixed * np.exp(log_lik)
        post /= post.sum(axis=1, keepdims=True)
        return b.floor + (1.0 - _H * b.floor) * post

    def _stopping(self, y: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(N, 2)`` next-step velocity [m/s] of the waiting hypothesis from ``y``, ``v`` now."""
        towards = -np.sign(y) * v[:, 1]  # [m/s] speed towards the road's centreline
        gap = np.abs(y) - self.stop_line  # [m] left to the stop line
        approaching = (towards > 0.0) & (gap > 0.05)
        # uniform deceleration v^2 / (2 gap) that stands the pedestrian at the stop line
        decel = np.where(approaching, towards**2 / (2.0 * np.maximum(gap, 0.05)), 0.0)
        scale = np.where(
            approaching, np.maximum(towards - decel * self.dt, 0.0) / np.maximum(towards, 1e-9),
            math.exp(-self.dt / self.params.stop_time),
        )
        return v * scale[:, None]
