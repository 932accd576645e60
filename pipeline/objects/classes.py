"""The 20 classes of the object set (thesis Section 5.4, Table 5.1, Figure 5.7) and how each is placed in a scene.

Plain constants, no geometry: the scenes of pipeline.sim read the class weights and placements from here too.
"""

from __future__ import annotations

#: The 20 classes of Section 5.4, in the order of its list; the index is the class label.
CLASSES = [
    "bottle", "bowl", "can", "box", "cup", "mug", "pan", "shaker", "plate", "fork",
    "spoon", "spatula", "knife", "teapot", "teacup", "ball", "dustpan", "scissors", "funnel", "jug",
]  # fmt: skip

#: Table 5.1: weight range of each class in grams (uniform per scene).
WEIGHT_RANGES_G: dict[str, tuple[float, float]] = {
    "bottle": (30, 70), "bowl": (50, 400), "box": (50, 500), "can": (200, 400), "cup": (30, 330),
    "fork": (40, 80), "pan": (150, 450), "plate": (40, 80), "scissors": (50, 150), "shaker": (100, 160),
    "spatula": (40, 80), "spoon": (40, 80), "teacup": (150, 250), "teapot": (500, 800), "jug": (80, 200),
    "knife": (50, 150), "mug": (250, 350), "funnel": (40, 80), "ball": (50, 70), "dustpan": (100, 150),
}  # fmt: skip

#: Section 5.4: thin, long objects stand in a cup of water; mugs and cups take any orientation (docs/architecture.md section 6.2).
IN_WATER_CUP = {"fork", "spoon", "spatula", "knife", "scissors"}
RANDOM_POSE = {"mug", "cup"}

#: The thesis profile's class sizes: 294 objects, 1 (dustpan) to 25 (bottles) per class (Section 5.4).
THESIS_COUNTS = {
    "bottle": 25, "bowl": 20, "can": 20, "box": 22, "cup": 18, "mug": 22, "pan": 14, "shaker": 14, "plate": 16,
    "fork": 14, "spoon": 16, "spatula": 12, "knife": 14, "teapot": 12, "teacup": 14, "ball": 10, "dustpan": 1,
    "scissors": 8, "funnel": 8, "jug": 14,
}  # fmt: skip


def placement_rule(class_name: str) -> str:
    """Placement of Section 5.4 (docs/architecture.md section 6.2): `in_water_cup`, `random` or `upright_turn`."""
    if class_name in IN_WATER_CUP:
        return "in_water_cup"
    if class_name in RANDOM_POSE:
        return "random"
    return "upright_turn"
