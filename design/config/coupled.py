"""The coupled gimbal's configuration (design/axes/coupled.toml): what the one-axis files leave open."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .load import integer, known, number, read_toml
from .schema import CONFIG_DIR, ConfigError

__all__ = ["COUPLED_TOML", "CoupledConfig", "load_coupled"]

COUPLED_TOML = CONFIG_DIR / "coupled.toml"


@dataclass(frozen=True)
class CoupledConfig:
    """What the one-axis configurations leave open (design/axes/coupled.toml): the empty inner
    body's moments about pitch and yaw (kg m^2, about the gimbal centre), the outer frame's
    roll and yaw moments as multiples of its pitch moment, the luggage's height (m), the ISE
    tolerance of the comparison and the Monte Carlo's batch width."""

    inner_pitch_moment: float
    inner_yaw_moment: float
    outer_roll_ratio: float
    outer_yaw_ratio: float
    luggage_height: float
    ise_tolerance: float
    chunk: int


_KEYS = {"inner": {"pitch_moment": "inner_pitch_moment", "yaw_moment": "inner_yaw_moment"},
         "outer": {"roll_ratio": "outer_roll_ratio", "yaw_ratio": "outer_yaw_ratio"},
         "luggage": {"height": "luggage_height"},
         "comparison": {"ise_tolerance": "ise_tolerance", "chunk": "chunk"}}


def load_coupled(path: Path = COUPLED_TOML) -> CoupledConfig:
    """Read and check design/axes/coupled.toml; a problem raises ConfigError naming its key."""
    data = read_toml(path)
    known(data, set(_KEYS), "coupled.")
    values = {}
    for section, keys in _KEYS.items():
        table = data.get(section)
        if not isinstance(table, dict):
            raise ConfigError(f"coupled.{section}: missing")
        known(table, set(keys), f"coupled.{section}.")
        for key, name in keys.items():
            where, v = f"coupled.{section}.{key}", table.get(key)
            if v is None:
                raise ConfigError(f"{where}: missing")
            if key == "chunk":
                integer(v, where, 1)
            else:
                number(v, where, positive=True)
            values[name] = v
    return CoupledConfig(**values)
