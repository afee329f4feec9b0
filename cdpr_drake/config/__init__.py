"""The scenario: its schema (`config.scenario`, with the `config.faults` and `config.sweep`
sections), its loading from YAML (`config.loading`) and its validation, once, at load
(`config.validation`). No Drake systems: the experiment layer (`cdpr_drake.experiment`) turns a
loaded scenario into a diagram."""

from .loading import default_scenario_path, dump_scenario, load_scenario, load_typed
from .scenario import (ControllerConfig, DampingConfig, DualSpaceAdaptiveConfig, DualSpaceCompositeAdaptiveConfig,
                       DualSpaceFeedforwardConfig, DrawingPointFrictionEstimateConfig, FrictionConfig,
                       JointPDConfig, NominalConfig, PayloadConfig, PlantConfig, RobotConfig, Scenario, ScenarioError,
                       WaypointConfig)
from .validation import build_model, first_infeasible_point, implausible_values, validate_scenario

__all__ = ["ControllerConfig", "DampingConfig", "DualSpaceAdaptiveConfig", "DualSpaceCompositeAdaptiveConfig",
           "DualSpaceFeedforwardConfig", "DrawingPointFrictionEstimateConfig", "FrictionConfig", "JointPDConfig",
           "NominalConfig", "PayloadConfig", "PlantConfig", "RobotConfig", "Scenario", "ScenarioError",
           "WaypointConfig", "build_model", "default_scenario_path", "dump_scenario",
           "first_infeasible_point", "implausible_values", "load_scenario", "load_typed",
           "validate_scenario"]
