"""The axis configurations (design/axes/<axis>.toml): their dataclasses (:mod:`.schema`), reading and
checking them (:mod:`.load`), and the coupled gimbal's file (:mod:`.coupled`)."""

from ..runtime.contract import AXES, GAIN_NAMES
from .load import config_from_dict, load_axis
from .schema import (
                     CONFIG_DIR,
                     FIT_MAX_DEGREE,
                     AxisConfig,
                     Case,
                     ConfigError,
                     ControllerConfig,
                     EstimatorConfig,
                     ExperimentConfig,
                     GainBounds,
                     Grid,
                     MonteCarloConfig,
                     ObjectiveConfig,
                     Physical,
                     PlantConfig,
                     ScenarioConfig,
                     SolverConfig,
                     StairsConfig,
)

__all__ = ["AXES", "CONFIG_DIR", "FIT_MAX_DEGREE", "GAIN_NAMES", "AxisConfig", "Case", "ConfigError",
           "ControllerConfig", "EstimatorConfig", "ExperimentConfig", "GainBounds", "Grid", "MonteCarloConfig",
           "ObjectiveConfig", "Physical", "PlantConfig", "ScenarioConfig", "SolverConfig", "StairsConfig",
           "config_from_dict", "load_axis"]
