"""The experiments' figures draw the numbers they are given: the law's points, each rate's branch, and
a prediction's fronts, read back from the figure's own lines; an unwritable --plot is one line."""
import numpy as np
import pytest

from tubedem.errors import UserInputError
from tubedem.study.figures import plot_law, plot_prediction, plot_rate_law

LAW = {"pressure_pa": [0.0, 1e6, 2e6], "solid_fraction": [0.55, 0.56, 0.565], "solid_fraction_spread": [0.0, 1e-3, 1e-3],
       "hill_kapila": {"phi0": 0.55, "slope_per_pa": 1e-7}, "jammed_exponential": {"phi0": 0.55, "phi_max": 0.57, "p_c_pa": 1e6},
       "unloading": {"pressure_pa": [2e6, 1e6], "solid_fraction": [0.565, 0.564], "solid_fraction_spread": [0.0, 0.0]}}


def _points(ax):
    return [np.asarray(line.get_xydata()) for line in ax.lines]


def test_the_law_figure_holds_the_law(tmp_path):
    fig = plot_law(LAW, tmp_path / "law.png", 3)
    ax = fig.axes[0]
    data = _points(ax)
    assert any(d.shape == (3, 2) and np.allclose(d, [[0, 0.55], [1, 0.56], [2, 0.565]]) for d in data)
    assert any(d.shape == (2, 2) and np.allclose(d, [[2, 0.565], [1, 0.564]]) for d in data)    # unloading
    # the Hill & Kapila curve starts at phi0 and rises
    hk = next(d for d in data if len(d) == 200)
    assert hk[0, 1] == pytest.approx(0.55) and hk[-1, 1] > 0.55
    assert (tmp_path / "law.png").stat().st_size > 5000


def test_each_rate_is_its_own_branch(tmp_path):
    law = {"laws": [{"strain_rate_per_s": r, "runs": [1, 2], "axial_stress_pa": [1e6, 2e6],
                     "solid_fraction": [0.56 - 1e-3 * k, 0.565 - 1e-3 * k], "solid_fraction_spread": [0, 0]}
                    for k, r in enumerate((5.0, 50.0))]}
    ax = plot_rate_law(law, tmp_path / "rate.png").axes[0]
    branches = [d for d in _points(ax) if len(d) == 2]
    assert len(branches) == 2 and np.allclose(branches[1][:, 1], [0.559, 0.564])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["5 1/s, 2 seed(s)", "50 1/s, 2 seed(s)"]


def test_the_prediction_figure_puts_both_fronts(tmp_path):
    frames = [{"time_s": t, "front_dem_m": 1e-3 * k, "front_continuum_m": 2e-3 * k, "amplitude_dem_pa": 1e6,
               "amplitude_continuum_pa": 2e6, "profile": {"s_m": [0, 1e-3], "dem_pa": [1e6, 0], "continuum_pa": [2e6, 0]}}
              for k, t in enumerate((1e-6, 2e-6, 3e-6))]
    fig = plot_prediction({"frames": frames}, tmp_path / "p.png")
    c = fig.axes[2]
    (dem, cont) = [np.asarray(line.get_xydata()) for line in c.lines]
    assert np.allclose(dem, [[1, 0], [2, 1], [3, 2]]) and np.allclose(cont[:, 1], [0, 2, 4])


def test_an_unwritable_plot_is_one_line(tmp_path):
    with pytest.raises(UserInputError, match="--plot"):
        plot_law(LAW, tmp_path / "no" / "such" / "dir" / "law.png", 3)
