"""Planning in forked processes gives the serial plan, spec for spec (experiments.sweep)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

SCRIPT = """
import json, sys
from hydra import compose, initialize_config_module
from uavbench.experiments import sweep
overrides = ["experiment=table2_embedded", "results_dir=RESULTS", "sweep.seeds.stop=2",
             "n_jobs=" + sys.argv[1]]
with initialize_config_module(version_base="1.3", config_module="uavbench.configs"):
    specs = sweep.plan(compose("config", overrides=overrides), overrides)
print(json.dumps({"forked": sweep.can_fork() and sys.argv[1] != "1", "specs": specs},
                 sort_keys=True, default=str))
"""


def _plan(n_jobs: int, results: str) -> dict:
    out = subprocess.run([sys.executable, "-c", SCRIPT.replace("RESULTS", results), str(n_jobs)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.slow  # two whole plans in fresh processes: 29 s on the 2-core AMD VM
def test_forked_planners_give_the_serial_plan(tmp_path):
    serial, forked = _plan(1, str(tmp_path)), _plan(2, str(tmp_path))
    assert forked["forked"] and not serial["forked"]  # the two paths were taken
    assert len(serial["specs"]) == 8 * 4 * 2 * 2  # algorithms x problems x variants x seeds
    assert forked["specs"] == serial["specs"]  # the same specs, in the same order
