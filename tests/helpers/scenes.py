"""The one scene-row fixture: a primitive object upright on the table, as a scene row (5.3.3, 5.4) and its built
scene, for the tests and benchmarks that need a known scene without the sampling stage."""

from __future__ import annotations

from pipeline.core import transforms as T
from pipeline.sim import scenes as S


def scene_row(*, scene_id="t", mass=0.3, friction=0.8, pos=(0.0, 0.0), yaw=0.0) -> dict:
    """A SCENE_SCHEMA-like row: upright with a turn of `yaw` about gravity, scale 1."""
    return dict(
        scene_id=scene_id,
        placement="upright_turn",
        scale=1.0,
        mass_kg=mass,
        friction=friction,
        pos_x=float(pos[0]),
        pos_y=float(pos[1]),
        quat=T.yaw_quat(yaw).tolist(),
    )


def primitive_scene(kind="can", size=(0.033, 0.06), *, with_hand=True, physics=None, **row) -> S.Scene:
    """The built scene of `scene_row(**row)` with a primitive object (`scenes.primitive_object_xml`)."""
    kw = {} if physics is None else {"physics": physics}
    return S.build_scene(scene_row(**row), S.primitive_object_xml(kind, size), with_hand=with_hand, **kw)
