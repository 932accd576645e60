"""Fifteen public meshes as a robotics user brings them (tests/data/meshes: compound V-HACD and procedural
objects, textured meshes split at UV seams, polygon soups, CAD exports with open sides; licences in its
LICENSE.txt): at least 90 % import, every repair is recorded, and the rejection says what to do."""

import re
from pathlib import Path

import pandas as pd
import pytest

from pipeline.objects import external as EXT
from pipeline.objects.meshes import check_as_loaded

FIXTURE = Path(__file__).parents[1] / "data" / "meshes"


@pytest.mark.slow
def test_public_meshes_import():
    table = pd.read_csv(FIXTURE / "meshes.csv").set_index("file")
    results = {row["file"]: (mesh, row.get("repair", ""), reason)
               for row, mesh, reason in EXT.import_external(FIXTURE, FIXTURE / "meshes.csv")}  # fmt: skip
    accepted = [f for f, (mesh, _, _) in results.items() if mesh is not None]
    assert len(results) == len(table) >= 10 and len(accepted) >= 0.9 * len(table), results
    for f in accepted:
        mesh, repair, _ = results[f]
        check_as_loaded(mesh)
        if repair:  # every change is written down with the volume it led to
            assert re.search(r"volume [\d.]+ -> [\d.]+ cm\^3", repair), (f, repair)
    for f in table.index[table.kind.str.startswith("compound")]:
        assert "welded" in results[f][1], (f, results[f])
    for f in ("soccerball.obj", "duck.obj"):  # UV seams are no holes: nothing to repair
        assert results[f][1] == "", (f, results[f])
    assert re.search(r"4 separate bodies .* at least \d+\.\d mm apart .* give one object per file",
                     results["microfeet.stl"][2])  # fmt: skip
