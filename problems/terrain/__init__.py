"""Single-UAV path planning over a DEM (docs/fidelity.md §P): DEMs, scenarios, cost, encodings.

``make_problem(**fields)`` builds a ``TerrainProblem`` from a ``configs/problem/*.yaml``'s fields;
``uavbench evaluate|download`` evaluates a waypoint file or downloads the Christmas Island DEMs.
"""

from uavbench.problems.terrain.cost import PaperCostParams, SpsoCostParams, paper_terms, spso_terms
from uavbench.problems.terrain.dem import (
    dem_directory,
    embedded_dem,
    load_dem,
    register_generated,
    resolve_dem,
)
from uavbench.problems.terrain.encoding import Cartesian, Spherical
from uavbench.problems.terrain.generator import generated_dem
from uavbench.problems.terrain.problem import TerrainProblem, make_problem
from uavbench.problems.terrain.scenario import Scenario, load_scenario, register_instances
from uavbench.problems.terrain.suite import instance_fields, is_instance

# the layers import downward only (dem, cost, kernel; encoding, scenario; problem; generator,
# suite): the upper ones fill the lower ones' registries here, so that ``resolve_dem`` builds
# ``generated:...`` DEMs and ``load_scenario`` / ``make_problem(suite=...)`` know the instances
register_generated(generated_dem)
register_instances(is_instance, instance_fields)

__all__ = [
    "Cartesian", "PaperCostParams", "Scenario", "Spherical", "SpsoCostParams", "TerrainProblem",
    "dem_directory", "embedded_dem", "load_dem", "load_scenario", "make_problem", "paper_terms",
    "resolve_dem", "spso_terms",
]
