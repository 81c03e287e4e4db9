"""The plant's sensor model: named sensor sets applied to every published sample (pure).

A sensor set gives each measured channel (the seven states and the derivatives a real
sensor provides) a noise std, an optional bias, a first-order lag and a quantization step,
in SI units as a data sheet states them. Every sample the plant publishes gets it: the
physics sub-samples of ``SensorBurst`` and the ``Sensors`` sample, which is the last of
them (one sensor, one reading per instant). ``GroundTruth`` stays exact.

Which derivatives are measured (``typical``; the others are published as NaN and flagged
in ``Sensors.valid_mask`` with ``SensorValid.NO_D_*``, so a consumer estimates them):

| channel | sensor | typical |
| --- | --- | --- |
| V | pitot-static airspeed | 0.1 m/s |
| alpha | vane | 2 mrad |
| h | barometric altimeter | 0.5 m |
| theta, eta | attitude (AHRS), dihedral encoder | 2 mrad |
| q, eta_dot | rate gyros (fuselage, outer panel) | 2 mrad/s |
| V' | accelerometer along the flight path | 0.02 m/s^2 |
| h' | vertical speed (baro-inertial) | 0.1 m/s |
| theta' | the pitch gyro (theta' = q: the same reading) | 2 mrad/s |
| eta' | the panel gyro (eta' = eta_dot: the same reading) | 2 mrad/s |
| alpha', q', eta_dot' | none: not published | |

The airspeed, attitude and gyro figures are the issue's (a pitot about 0.1 m/s rms at
100 Hz, attitude about 2 mrad, gyros about 2 mrad/s); altitude, accelerometer and vertical
speed are typical small-UAV figures. ``ideal`` (the default) is exact and measures every
derivative. A scale factor multiplies every std and bias (``typical`` at 1/100 is
``scale=0.01``).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from plant_sim.boundary import STATE_TO_SI

N_STATES = 7
CHANNEL_NAMES = ("airspeed", "alpha", "altitude", "theta", "q", "eta", "eta_dot",
                 "d_airspeed", "d_alpha", "d_altitude", "d_theta", "d_q", "d_eta",
                 "d_eta_dot")
"""The 14 measured slots: the states (0-6) and their derivatives (7-13), in state order."""


class SensorSetName(enum.IntEnum):
    """Named sensor sets (the values are those of the ``SimSensors`` message)."""

    IDEAL = 0
    TYPICAL = 1


@dataclass(frozen=True)
class ChannelSpec:
    """One channel's errors in SI units (std and bias in the channel's unit)."""

    std: float = 0.0
    bias: float = 0.0
    lag_s: float = 0.0
    quant: float = 0.0

    def __post_init__(self) -> None:
        for name in ("std", "bias", "lag_s", "quant"):
            v = getattr(self, name)
            if not math.isfinite(v) or (name != "bias" and v < 0):
                need = "finite" if name == "bias" else "finite and >= 0"
                raise ValueError(f"sensor {name} must be {need}, got {v}")


@dataclass(frozen=True)
class SensorSet:
    """A named set: the channels' specs and which derivatives are measured, and from what.

    ``derivative_source[i]`` is the slot a measured derivative of state i is read from:
    ``7 + i`` (its own sensor) or another slot (theta' is the q gyro's reading); a state
    whose derivative is not measured has no entry.
    """

    name: str
    channels: dict[str, ChannelSpec] = field(default_factory=dict)
    derivative_source: dict[int, int] = field(
        default_factory=lambda: {i: N_STATES + i for i in range(N_STATES)})

    @property
    def ideal(self) -> bool:
        return (not any(c.std or c.bias or c.lag_s or c.quant for c in self.channels.values())
                and len(self.derivative_source) == N_STATES
                and all(self.derivative_source[i] == N_STATES + i for i in range(N_STATES)))

    def missing_derivatives(self) -> tuple[int, ...]:
        return tuple(i for i in range(N_STATES) if i not in self.derivative_source)

    def scaled(self, factor: float) -> SensorSet:
        """This set with every std and bias multiplied by ``factor`` (>= 0)."""
        if not (math.isfinite(factor) and factor >= 0):
            raise ValueError(f"sensor scale must be finite and >= 0, got {factor}")
        return SensorSet(f"{self.name} x{factor:g}" if factor != 1 else self.name,
                         {k: ChannelSpec(c.std * factor, c.bias * factor, c.lag_s, c.quant)
                          for k, c in self.channels.items()},
                         dict(self.derivative_source))


IDEAL = SensorSet("ideal")
TYPICAL = SensorSet("typical", {
    "airspeed": ChannelSpec(std=0.1),
    "alpha": ChannelSpec(std=2e-3),
    "altitude": ChannelSpec(std=0.5),
    "theta": ChannelSpec(std=2e-3),
    "q": ChannelSpec(std=2e-3),
    "eta": ChannelSpec(std=2e-3),
    "eta_dot": ChannelSpec(std=2e-3),
    "d_airspeed": ChannelSpec(std=0.02),
    "d_altitude": ChannelSpec(std=0.1),
}, {0: 7, 2: 9, 3: 4, 5: 6})
SETS = {SensorSetName.IDEAL: IDEAL, SensorSetName.TYPICAL: TYPICAL}


def sensor_set(name: str | SensorSetName, scale: float = 1.0) -> SensorSet:
    """A named set (``ideal``, ``typical``), scaled; ``ValueError`` for an unknown name."""
    if isinstance(name, str):
        try:
            name = SensorSetName[name.strip().upper()]
        except KeyError:
            raise ValueError(f"unknown sensor set {name!r}; use one of "
                             f"{', '.join(n.name.lower() for n in SensorSetName)}") from None
    return SETS[SensorSetName(name)].scaled(scale)


def custom_noise_set(airspeed_m_s: float, angle_rad: float, rate_rad_s: float) -> SensorSet:
    """The plant's older ``--noise-*`` options: the same std on a state and its derivative,
    every derivative published (marked measured)."""
    std = {"airspeed": airspeed_m_s, "alpha": angle_rad, "theta": angle_rad,
           "q": rate_rad_s, "eta": angle_rad, "eta_dot": rate_rad_s}
    ch = {}
    for i, name in enumerate(CHANNEL_NAMES[:N_STATES]):
        s = std.get(name, 0.0)
        if s:
            ch[name] = ChannelSpec(std=s)
            ch[CHANNEL_NAMES[N_STATES + i]] = ChannelSpec(std=s)
    return SensorSet("custom", ch)


_SLOT_TO_SI = np.concatenate([STATE_TO_SI, STATE_TO_SI])


class SensorModel:
    """Applies a ``SensorSet`` to rows ``[x (7), x_dot (7)]`` (imperial), one row per
    physics sub-sample, with seeded noise and the lag filters' states kept between calls."""

    def __init__(self, sset: SensorSet, seed: int = 0) -> None:
        self.set = sset
        self.rng = np.random.default_rng(seed)
        n = 2 * N_STATES
        si = _SLOT_TO_SI
        spec = [sset.channels.get(name, ChannelSpec()) for name in CHANNEL_NAMES]
        self.std = np.array([c.std for c in spec]) / si  # SI -> imperial
        self.bias = np.array([c.bias for c in spec]) / si
        self.lag_s = np.array([c.lag_s for c in spec])
        self.quant = np.array([c.quant for c in spec]) / si
        self.source = np.arange(n)
        for i in range(N_STATES):
            if i in sset.derivative_source:
                self.source[N_STATES + i] = sset.derivative_source[i]
        self.missing = np.array([N_STATES + i for i in sset.missing_derivatives()], int)
        self.ideal = sset.ideal
        self._lagged: np.ndarray | None = None
        self._noisy = bool(np.any(self.std > 0))
        self._biased = bool(np.any(self.bias != 0))
        self._quantized = bool(np.any(self.quant > 0))
        self._lags = bool(np.any(self.lag_s > 0))

    def reset(self) -> None:
        """Forget the lag filters' states (the plant was reset)."""
        self._lagged = None

    def apply(self, rows: np.ndarray, h_s: float) -> np.ndarray:
        """The measured rows for true ``rows`` (n, 14) sampled every ``h_s`` seconds."""
        if self.ideal:
            return rows
        out = np.array(rows, float, copy=True)
        if self._lags:
            out = self._lag(out, h_s)
        if self._noisy:
            out += self.std * self.rng.standard_normal(out.shape)
        if self._biased:
            out += self.bias
        if self._quantized:
            q = self.quant
            nz = q > 0
            out[:, nz] = np.round(out[:, nz] / q[nz]) * q[nz]
        out = out[:, self.source]  # theta' is the q gyro's reading, eta' the panel gyro's
        if self.missing.size:
            out[:, self.missing] = np.nan
        return out

    def _lag(self, rows: np.ndarray, h_s: float) -> np.ndarray:
        a = np.where(self.lag_s > 0, np.exp(-h_s / np.maximum(self.lag_s, 1e-300)), 0.0)
        y = self._lagged if self._lagged is not None else rows[0].copy()
        for k in range(rows.shape[0]):
            y = a * y + (1.0 - a) * rows[k]
            rows[k] = y
        self._lagged = y.copy()
        return rows
