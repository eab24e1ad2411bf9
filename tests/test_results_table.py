"""Results rows' standard errors against hand-worked numbers, and how the table prints them."""

import numpy as np
from rich.console import Console

from mjx_harvest.envs import harvest_scene, harvest_table
from mjx_harvest.results_table import standard_error


def _harvest_totals() -> dict[str, np.ndarray]:
    """Four episodes: three harvested, one collided; energies 1, 2, 3, 4 J."""
    totals = {k: np.zeros(4) for k in ("score", "time_s", "nan_action")}
    totals |= {f"collision_{k}": np.zeros(4) for k in harvest_scene.COLLISION_KINDS}
    totals["success"] = np.array([1.0, 1.0, 1.0, 0.0])
    totals["collision"] = np.array([0.0, 0.0, 0.0, 1.0])
    totals["energy_j"] = np.array([1.0, 2.0, 3.0, 4.0])
    return totals


def test_standard_error_of_a_rate_and_of_a_mean():
    # p = 3/4 over 4 episodes: sqrt(0.75 * 0.25 / 4) = sqrt(3) / 8.
    assert np.isclose(standard_error(np.array([True, True, True, False])), np.sqrt(3) / 8)
    # 1, 2, 3, 4: variance 1.25 about the mean 2.5, so sqrt(1.25 / 4).
    assert np.isclose(standard_error(np.array([1.0, 2.0, 3.0, 4.0])), np.sqrt(1.25) / 2)


def test_harvest_row_carries_each_columns_standard_error():
    row = harvest_table.summarise(_harvest_totals())
    assert np.isclose(row["success_rate_se"], np.sqrt(3) / 8)
    assert np.isclose(row["collision_rate_se"], np.sqrt(3) / 8)
    assert np.isclose(row["energy_j_se"], np.sqrt(1.25) / 2)
    assert row["time_s_se"] == 0.0


def test_printed_table_shows_value_and_standard_error():
    console = Console(record=True, width=200)
    harvest_table.TABLE.print({"osc_rl": harvest_table.summarise(_harvest_totals())}, console)
    text = console.export_text()
    assert "75.0% ± 21.7%" in text and "2.5 ± 0.6" in text  # sqrt(3)/8 = 0.2165, sqrt(1.25)/2 = 0.559
    assert "98.0%" in text and "98.0% ±" not in text  # the paper's row has no standard error
