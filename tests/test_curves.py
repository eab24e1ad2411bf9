"""Learning-curve plots: every metric or a chosen few, and a clear error on a missing one."""

import matplotlib.image
import pytest

from mjx_harvest.curves import curves_figure, plot_curves

ROWS = [{"chunk": c, "seed": s, "env_steps": 100 * c, "wall_clock_s": 1.0 * c, "episode_return": c + s,
         "alpha": 0.5 ** c, "eval_score": None if c % 2 else 2.0 * c} for c in range(4) for s in range(2)]


def _panels_wide_high(path):
    """The PNG's size in panels (4.2 x 3.0 inches each at 110 dpi)."""
    height, width = matplotlib.image.imread(path).shape[:2]
    return round(width / (4.2 * 110)), round(height / (3.0 * 110))


def test_every_metric_by_default_and_only_the_chosen_ones_on_request(tmp_path):
    plot_curves(ROWS, tmp_path / "all.png")
    assert _panels_wide_high(tmp_path / "all.png") == (3, 1)
    plot_curves(ROWS, tmp_path / "two.png", metrics=("eval_score", "alpha"))
    assert _panels_wide_high(tmp_path / "two.png") == (2, 1)


def test_a_metric_the_run_lacks_names_the_choices(tmp_path):
    with pytest.raises(ValueError, match="no metric eval_success in this run; choose from alpha, episode_return"):
        plot_curves(ROWS, tmp_path / "x.png", metrics=("eval_success",))


def test_a_metric_logged_once_shows_on_the_training_runs_axis():
    rows = [{**r, "eval_success": 0.5 if r["chunk"] == 3 else None} for r in ROWS]
    fig = curves_figure(rows, metrics=("episode_return", "eval_success"))
    returns, success = fig.axes[:2]
    (point, _) = success.lines  # one per seed
    assert list(point.get_xdata()) == [300] and point.get_marker() == "o"
    assert success.get_xlim() == returns.get_xlim() and returns.get_xlim()[0] <= 0 < 300 <= returns.get_xlim()[1]
    matplotlib.pyplot.close(fig)
