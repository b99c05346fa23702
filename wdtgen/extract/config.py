"""Configuration of the path-extraction stage."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import ConfigError

METHODS = ("cp", "svd")


@dataclass(frozen=True)
class ExtractConfig:
    """Top-E path estimation from beam-sweep tensors.

    method           "cp" (CP / PARAFAC, default) or "svd" (the original study's estimator)
    rank             CP rank / number of singular components examined
    n_paths          E, paths reported per link (<= rank)
    aoa_grid_deg     AoA scan grid step [deg] (<= 1), refined by parabolic interpolation
    aod_grid_deg     AoD scan grid step [deg], refined likewise (between codewords)
    delay_grid_samples  delay scan step [samples] within the window
    noise_floor_db   a component is valid when its energy, projected on the fitted array and
                     pulse models, exceeds the noise power per sample by this much [dB]; the
                     default sits above what pure-noise tensors of the default size produce
                     (docs/antenna-channel.md)
    min_snr_db       ... and its estimated beamformed SNR reaches this [dB] (default 10: weaker
                     components are noise or leakage fits as often as paths)
    detect_db        links without a valid CP component (the HOSVD start is noise-dominated below
                     ~17 dB beamformed SNR) get a structured matched-filter scan of the raw tensor
                     (wdtgen.extract.detect); its peak, if at least this far above the noise power
                     per sample [dB], starts a rank-1 fit that becomes the link's one valid
                     component. Calibrated on pure-noise tensors (docs/antenna-channel.md);
                     None disables the scan. CP only.
    max_iter, tol    ALS iteration cap and relative fit-change tolerance
    ridge            Tikhonov term of the ALS normal equations, relative to their mean diagonal;
                     keeps nearly collinear components (unresolved multipath) from diverging
                     (0.03: best AoA/AoD tails on traced links, docs/antenna-channel.md)
    n_full_iter      extra ALS sweeps on the full (uncompressed) tensor after the compressed fit
    merge_aoa_deg, merge_aod_deg, merge_delay_samples
                     resolution cell: of two valid components closer than all three of these
                     (AoA [deg], AoD [deg], delay [samples]) the weaker is a duplicate of the
                     stronger (a rank-R fit splitting one path) and is dropped; the defaults are
                     about the half-power beamwidths of the 1x8 RX and 2x4 TX arrays and one
                     sample (docs/antenna-channel.md); 0 disables a criterion (never merge)
    leakage_db       a valid component sharing two of the three cells with a stronger one and more
                     than this much weaker [dB] is leakage of it (the residual a rank-R fit leaves
                     in a sidelobe of the array, codebook or pulse) and is dropped (0: keep)
    chunk_links      links processed per batch (memory bound)
    """

    method: str = "cp"
    rank: int = 5
    n_paths: int = 5
    aoa_grid_deg: float = 1.0
    aod_grid_deg: float = 1.0
    delay_grid_samples: float = 0.1
    noise_floor_db: float = 12.0
    min_snr_db: float = 10.0
    detect_db: float | None = 12.5
    max_iter: int = 30
    tol: float = 1e-6
    ridge: float = 0.03
    n_full_iter: int = 1
    merge_aoa_deg: float = 10.0
    merge_aod_deg: float = 20.0
    merge_delay_samples: float = 1.0
    leakage_db: float = 10.0
    chunk_links: int = 512

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(
                f"ExtractConfig.method must be one of {', '.join(METHODS)}, got {self.method!r}"
            )
        if not (isinstance(self.rank, int) and 1 <= self.rank <= 24):
            raise ConfigError(f"ExtractConfig.rank must be an int in [1, 24], got {self.rank!r}")
        if not (isinstance(self.n_paths, int) and 1 <= self.n_paths <= self.rank):
            raise ConfigError(
                f"ExtractConfig.n_paths must be an int in [1, rank={self.rank}], "
                f"got {self.n_paths!r}"
            )
        if not 0 < self.aoa_grid_deg <= 1.0:
            raise ConfigError("ExtractConfig.aoa_grid_deg must be in (0, 1] degree")
        if not 0 < self.aod_grid_deg <= 15.0:
            raise ConfigError("ExtractConfig.aod_grid_deg must be in (0, 15] degrees")
        if not 0 < self.delay_grid_samples <= 1.0:
            raise ConfigError("ExtractConfig.delay_grid_samples must be in (0, 1]")
        if not math.isfinite(self.noise_floor_db):
            raise ConfigError("ExtractConfig.noise_floor_db must be finite")
        if isinstance(self.min_snr_db, bool) or not isinstance(self.min_snr_db, int | float):
            raise ConfigError("ExtractConfig.min_snr_db must be a number [dB]")
        if self.detect_db is not None and (
            isinstance(self.detect_db, bool)
            or not isinstance(self.detect_db, int | float)
            or not math.isfinite(self.detect_db)
        ):
            raise ConfigError("ExtractConfig.detect_db must be a finite number [dB] or None")
        if self.max_iter < 1 or self.tol <= 0 or self.ridge < 0 or self.n_full_iter < 0:
            raise ConfigError("ExtractConfig: max_iter >= 1, tol > 0, ridge >= 0, n_full_iter >= 0")
        if not (isinstance(self.leakage_db, int | float) and 0 <= self.leakage_db <= 100):
            raise ConfigError("ExtractConfig.leakage_db must be in [0, 100] dB")
        for name in ("merge_aoa_deg", "merge_aod_deg", "merge_delay_samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0 <= v <= 360:
                raise ConfigError(f"ExtractConfig.{name} must be a number in [0, 360], got {v!r}")
        if self.chunk_links < 1:
            raise ConfigError("ExtractConfig.chunk_links must be >= 1")

    def to_dict(self) -> dict:
        return asdict(self)
