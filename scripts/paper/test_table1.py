"""docs/paper_table1.md's argument: our pair's Table I extremes follow from the wake's
geometry, and the paper's max and min rows need two different wake lengths sigma."""

from pathlib import Path

import table1

PAIR = Path(__file__).resolve().parents[2] / "config" / "pair.yaml"


def test_our_table_one_extremes_are_the_start_and_the_seat():
    f = table1.figures(str(PAIR))
    assert abs(f["E_seat_ours"] - (-1.09)) < 0.005  # the run's rear minimum (docs/paper_table1.md)
    assert abs(f["E_start_ours"] - (-0.33)) < 0.01  # the run's rear maximum
    assert abs(f["span_ratio_seat_over_start"] - 1.0) < 1e-3


def test_no_single_wake_length_gives_the_papers_max_and_min_rows():
    f = table1.figures(str(PAIR))
    assert f["sigma_over_mu_from_rear"] < 0.45
    assert f["sigma_over_mu_from_front"] > 1.05
    # and no single constant on E fits both the rear's minimum and the start
    assert f["c_from_min_rear"] / f["c_from_max"] > 5
