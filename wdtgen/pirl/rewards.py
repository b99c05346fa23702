"""Physics-informed reward shaping of the global navigation policy (numpy only).

One *global step* t moves the robot from p_t to p_{t+1} through the local positions
p_t = q_0, q_1, ..., q_K = p_{t+1}; the policy chose the world-frame heading theta_t at p_t.
The study's augmented cost of a global step (the cost equation, our default ``pirl``) is

    C_t = C_dist + lambda_LS * C_LS + lambda_AoA * C_AoA + lambda_SNR * C_SNR,  r_t = -C_t

    C_dist = (d(p_{t+1}) - d(p_t)) / d_scale         geodesic distance d to the target [m]
    C_LS   = sum_k max(0, l(q_{k+1}) - l(q_k))         increases of the TRUE link state l along the
                                                      path (0 LOS, 1 NLOS1, 2 NLOS2, 3 outage)
    C_AoA  = |wrap(theta_t - AoA_t)| / pi             if l(p_t) <= 1 (LOS / first-order NLOS),
                                                      AoA_t of the strongest estimated path at p_t
    C_SNR  = |wrap(theta_t - nu_t)| / pi              if l(p_t) >= 2, nu_t from
                                                      :func:`best_snr_direction`

with lambda_LS / lambda_AoA / lambda_SNR = 1.0 / 0.5 / 0.3. The angle terms lie in [0, 1].

``pirl-printed`` is the study's printed piecewise global reward: a distance shaping
zeta_1 exp(-zeta_2 c_t) of the remaining geodesic distance c_t = d(p_{t+1}) [m] in LOS and
first-order NLOS, the distance itself in higher-order NLOS, each multiplied by the link-state
factor, minus the angle term of the branch:

    r_t = zeta_1 exp(-zeta_2 c_t) (1 - lambda_LS C_LS_end) - lambda_AoA C_AoA     if l(p_t) <= 1
    r_t = -(c_t / d_scale) (1 + lambda_LS C_LS_end) - lambda_SNR C_SNR              if l(p_t) >= 2

with C_LS_end = 1[l(p_{t+1}) > l(p_t)] (the link-state term compares the step's two end points).
The paper's text is not in this repository; this form follows its description (a shaping
zeta_1 exp(-zeta_2 c_t) multiplied by the link-state term) and the authors' public code
(github.com/Panshark/PIRL-WIN, ``main.py``: ``600 exp(-0.1 d) - |dAoA|`` in LOS / NLOS1 with d in
5 cm map cells and the AoA error in degrees, ``-d - 180`` otherwise), rescaled to this module's
units: zeta_1 = 600 / 180 = 3.33 (the AoA error is in [0, 1] here, 1 = 180 deg) and
zeta_2 = 0.1 per 5 cm = 2 per metre.
``nprl`` keeps only C_dist; ``no-snr`` replaces C_SNR in higher-order NLOS by the
relative-distance cost (d(p_{t+1}) - d(p_t)) / d(p_t); ``no-ls`` replaces C_LS by the constant 1
(the study's ablations).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ConfigError

REWARD_KINDS = ("pirl", "nprl", "no-snr", "no-ls", "pirl-printed")
#: Link-state code of higher-order NLOS (the C_AoA / C_SNR switch; outage counts as >= 2).
NLOS2 = 2


@dataclass(frozen=True)
class RewardConfig:
    """Reward selection and weights.

    kind            one of :data:`REWARD_KINDS`
    lambda_ls       weight of the link-state-increase cost
    lambda_aoa      weight of the AoA-alignment cost
    lambda_snr      weight of the best-SNR-direction cost
    distance_scale_m  metres of geodesic progress per unit of reward
    success_bonus   added to the reward of the step that reaches the target (0 = pure cost eq.)
    snr_range_m     how far along each direction :func:`best_snr_direction` averages [m]
    snr_floor_db    SNR [dB] assigned to RX points without any detected path (outage)
    direction_step_deg  angular step of the best-SNR direction search [deg]
    zeta_1 / zeta_2 the distance shaping of ``pirl-printed`` (3.33, 2.0 per metre)
    """

    kind: str = "pirl"
    lambda_ls: float = 1.0
    lambda_aoa: float = 0.5
    lambda_snr: float = 0.3
    distance_scale_m: float = 1.0
    success_bonus: float = 0.0
    snr_range_m: float = 7.5
    snr_floor_db: float = -10.0
    direction_step_deg: float = 10.0
    zeta_1: float = 600.0 / 180.0
    zeta_2: float = 2.0

    def __post_init__(self) -> None:
        if self.kind not in REWARD_KINDS:
            raise ConfigError(
                f"unknown reward {self.kind!r}; choose one of {', '.join(REWARD_KINDS)}"
            )
        for name in ("lambda_ls", "lambda_aoa", "lambda_snr", "success_bonus", "zeta_1", "zeta_2"):
            if getattr(self, name) < 0:
                raise ConfigError(f"reward {name} must be >= 0, got {getattr(self, name)}")
        if self.distance_scale_m <= 0 or self.snr_range_m <= 0:
            raise ConfigError("reward distance_scale_m and snr_range_m must be > 0")
        if not 0 < self.direction_step_deg <= 90 or (360.0 / self.direction_step_deg) % 1:
            raise ConfigError("direction_step_deg must divide 360 and lie in (0, 90]")

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def uses_ls(self) -> bool:
        return self.kind in ("pirl", "no-snr", "no-ls", "pirl-printed")

    @property
    def uses_aoa(self) -> bool:
        return self.kind != "nprl"

    @property
    def uses_snr(self) -> bool:
        return self.kind in ("pirl", "no-ls", "pirl-printed")


def wrap_angle_rad(a) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def angle_cost(heading_rad, target_rad) -> np.ndarray:
    """|wrap(heading - target)| / pi in [0, 1]; 0 where ``target_rad`` is NaN (no direction)."""
    d = np.abs(wrap_angle_rad(np.asarray(heading_rad) - np.asarray(target_rad))) / np.pi
    return np.where(np.isfinite(target_rad), d, 0.0)


def link_state_increase(states) -> int:
    """C_LS: the sum of the increases of the link-state sequence ``states (K+1,)`` (decreases are
    not rewarded)."""
    s = np.asarray(states, np.int64)
    return int(np.clip(np.diff(s), 0, None).sum()) if s.size > 1 else 0


@dataclass(frozen=True)
class StepPhysics:
    """What the reward of one global step needs (true quantities come from the store).

    heading_rad     chosen world-frame direction theta_t [rad]
    geo_before_m    geodesic distance to the target at p_t [m]
    geo_after_m     geodesic distance to the target at p_{t+1} [m]
    path_states     (K+1,) true link states at q_0 = p_t, ..., q_K = p_{t+1}
    aoa_rad         strongest estimated AoA at p_t [rad] (NaN when no path)
    nu_rad          best-SNR direction at p_t [rad] (NaN when unknown)
    success         the step reached the target
    """

    heading_rad: float
    geo_before_m: float
    geo_after_m: float
    path_states: np.ndarray
    aoa_rad: float
    nu_rad: float
    success: bool = False


def cost_terms(p: StepPhysics) -> dict[str, float]:
    """The unweighted terms of one global step: C_dist, C_LS (sum of increases), C_LS_end
    (end-point indicator), C_AoA, C_SNR, the relative-distance cost ``rel`` and the remaining
    distance ``remaining`` c_t = d(p_{t+1}) [m]."""
    states = np.asarray(p.path_states, np.int64)
    ls0 = int(states[0])
    d0 = p.geo_before_m if np.isfinite(p.geo_before_m) else 0.0
    d1 = p.geo_after_m if np.isfinite(p.geo_after_m) else d0
    return {
        "dist": float(d1 - d0),
        "ls": float(link_state_increase(states)),
        "ls_end": float(states[-1] > states[0]),
        "aoa": float(angle_cost(p.heading_rad, p.aoa_rad)) if ls0 < NLOS2 else 0.0,
        "snr": float(angle_cost(p.heading_rad, p.nu_rad)) if ls0 >= NLOS2 else 0.0,
        "rel": float((d1 - d0) / d0) if (ls0 >= NLOS2 and d0 > 1e-9) else 0.0,
        "remaining": float(d1),
    }


def step_reward(cfg: RewardConfig, p: StepPhysics) -> tuple[float, dict[str, float]]:
    """(reward r_t, unweighted cost terms) of one global step under ``cfg`` (module docstring)."""
    c = cost_terms(p)
    ls0 = int(np.asarray(p.path_states)[0])
    if cfg.kind == "pirl-printed":
        if ls0 < NLOS2:
            shaping = cfg.zeta_1 * np.exp(-cfg.zeta_2 * c["remaining"])
            reward = shaping * (1.0 - cfg.lambda_ls * c["ls_end"]) - cfg.lambda_aoa * c["aoa"]
        else:
            reward = (
                -(c["remaining"] / cfg.distance_scale_m) * (1.0 + cfg.lambda_ls * c["ls_end"])
                - cfg.lambda_snr * c["snr"]
            )
    else:
        cost = c["dist"] / cfg.distance_scale_m
        if cfg.kind == "no-ls":
            cost += cfg.lambda_ls * 1.0  # C_LS replaced by a constant
        elif cfg.uses_ls:
            cost += cfg.lambda_ls * c["ls"]
        if cfg.uses_aoa:
            cost += cfg.lambda_aoa * c["aoa"]
        if cfg.kind == "no-snr":
            cost += cfg.lambda_snr * c["rel"]  # C_SNR replaced by the relative-distance cost
        elif cfg.uses_snr:
            cost += cfg.lambda_snr * c["snr"]
        reward = -cost
    reward += cfg.success_bonus if p.success else 0.0
    return float(reward), c


# --- the best-SNR direction nu_t ------------------------------------------------------------------
def strongest_snr_db(scene, tx: int, floor_db: float) -> np.ndarray:
    """(R,) SNR [dB] of the strongest estimated path of target ``tx`` at every RX point,
    ``floor_db`` where no path was detected."""
    snr = np.asarray(scene.est_snr_db[tx], np.float64)
    best = np.max(np.where(np.isfinite(snr), snr, -np.inf), axis=-1)
    return np.where(np.isfinite(best), best, floor_db)


def _direction_samples(scene, xy, step_deg, range_m):
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    angles = np.radians(np.arange(0.0, 360.0, step_deg))
    ds = scene.rx_spacing_m
    s = ds * np.arange(1, max(1, int(np.floor(range_m / ds))) + 1)
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # (D, 2)
    pts = xy[:, None, None, :] + s[None, None, :, None] * u[None, :, None, :]  # (N, D, S, 2)
    return xy, angles, pts


def best_snr_direction(
    scene,
    tx: int,
    xy,
    range_m: float = 7.5,
    step_deg: float = 10.0,
    floor_db: float = -10.0,
) -> tuple[np.ndarray, np.ndarray]:
    """nu_t: the direction of the highest average SNR seen from positions ``xy (N, 2)`` [m].

    Algorithm (vectorised over positions x directions x samples):
    1. directions theta_k = k * ``step_deg`` (world frame, counter-clockwise from +x);
    2. along each, sample points every RX-grid pitch up to ``range_m``; a direction ends at the
       first sample off free floor (what lies behind a wall is not reachable that way);
    3. each sample takes the strongest-path SNR [dB] of its nearest RX grid point (``floor_db`` in
       outage) and a direction scores the mean over its samples (-inf with none: facing a wall);
    4. the best score wins (ties: the smallest angle).

    Returns (nu_rad (N,) in [0, 2 pi), mean SNR [dB] (N, D)).
    """
    xy, angles, pts = _direction_samples(scene, xy, step_deg, range_m)
    field = strongest_snr_db(scene, tx, floor_db)
    free = scene.is_free(pts)
    reach = np.cumprod(free, axis=-1).astype(bool)
    snr = field[scene.nearest_rx(pts)]
    count = reach.sum(axis=-1)
    mean = np.where(count > 0, (snr * reach).sum(axis=-1) / np.maximum(count, 1), -np.inf)
    return angles[np.argmax(mean, axis=-1)], mean


def best_snr_direction_reference(
    scene, tx: int, xy, range_m: float = 7.5, step_deg: float = 10.0, floor_db: float = -10.0
) -> np.ndarray:
    """Slow reference of :func:`best_snr_direction` (explicit loops); returns nu (N,) [rad]."""
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    ds = scene.rx_spacing_m
    n_s = max(1, int(np.floor(range_m / ds)))
    out = np.empty(len(xy))
    for i, p in enumerate(xy):
        best, best_a = -np.inf, 0.0
        for k in range(int(round(360.0 / step_deg))):
            a = np.radians(k * step_deg)
            vals = []
            for j in range(1, n_s + 1):
                q = p + j * ds * np.array([np.cos(a), np.sin(a)])
                if not scene.is_free(q):
                    break
                snr = scene.est_snr_db[tx, int(scene.nearest_rx(q))]
                snr = snr[np.isfinite(snr)]
                vals.append(float(snr.max()) if snr.size else floor_db)
            if vals and np.mean(vals) > best:
                best, best_a = float(np.mean(vals)), a
        out[i] = best_a
    return out
