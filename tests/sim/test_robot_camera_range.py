"""The trial's fixed robot camera (sim.robot_camera, Figure 5.8's red point) lies inside the training views'
sampled range (sim.scenes: 5.3.3 step 2's 45-75 cm, 30-57 degrees): the networks score the trial's candidates in
a view like those they were trained on (5.6). Checked for the schema's defaults, config.yaml and every profile."""

from pathlib import Path

import pytest
import yaml

from pipeline.config import validate_config

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = {"schema": {}, "config.yaml": yaml.safe_load((ROOT / "config.yaml").read_text())}
CONFIGS |= {p.name: yaml.safe_load(p.read_text()) for p in sorted((ROOT / "profiles").glob("*.yaml"))}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_robot_camera_inside_the_training_views(name):
    sim = validate_config(CONFIGS[name] or {})["sim"]
    rc, sc = sim["robot_camera"], sim["scenes"]
    lo, hi = sc["distance"]
    assert lo <= rc["distance"] <= hi, f"{name}: robot camera at {rc['distance']} m, training views {lo}-{hi} m"
    lo, hi = sc["elevation_deg"]
    assert lo <= rc["elevation_deg"] <= hi, f"{name}: robot camera at {rc['elevation_deg']} deg, views {lo}-{hi}"
