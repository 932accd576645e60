import numpy as np
import pandas as pd

from pipeline.experiments.inspection import figure, project_to_layer1, render


def tables():
    # layer 1: rids 0..3; layer 2: rid 0 = (0, 1), rid 1 = (1, 2); layer 3: rid 0 = (0, 1) -> layer-1 {0, 1, 2}
    return pd.DataFrame(
        {
            "layer": [1, 1, 1, 1, 2, 2, 3],
            "rid": [0, 1, 2, 3, 0, 1, 0],
            "x": [1, 5, 9, 20, 3, 7, 2],
            "y": [1, 5, 9, 20, 3, 7, 2],
            "part": [0, 1, 2, 3, 0, 1, 0],
            "children": [[], [], [], [], [0, 1], [1, 2], [0, 1]],
        }
    )


def test_projection_follows_children_down():
    sup = project_to_layer1(tables(), 3, [0])
    assert sorted(zip(sup.x, sup.part)) == [(1, 0), (5, 1), (9, 2)]
    assert set(sup.root) == {0}
    sup2 = project_to_layer1(tables(), 2, [0, 1])
    assert sorted(sup2[sup2.root == 1].x) == [5, 9]


def test_render_colours_the_support(tmp_path):
    from pipeline.chop.features import gabor_filters
    from pipeline.core.formats import save_figure

    img = np.zeros((28, 28), np.uint8)
    sup = project_to_layer1(tables(), 3, [0])
    rgb = render(img, sup, gabor_filters(6))
    assert rgb.shape == (28, 28, 3) and rgb[9, 9].sum() > 0 and rgb[20, 20].sum() == 0
    save_figure(figure([img], [sup], ["t"], gabor_filters(6)), tmp_path / "i.png")
