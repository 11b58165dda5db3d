"""How the campaign report says numbers and tests (scenarios/campaign/report_wording.py)."""

from __future__ import annotations

from quadcosim.scenarios.campaign import report_wording


def test_paired_sentences():
    record = {
        "scenario": "figure8",
        "levels": {},
        "metric": "rmse_m",
        "a": "parallel",
        "b": "mpc",
        "n": 50,
        "median_diff": -0.0041,
        "ci95": [-0.0050, -0.0032],
        "p": 1e-10,
        "p_holm": 3e-9,
    }
    expected = (
        "parallel beats mpc on figure8 rmse_m: median \N{MINUS SIGN}4.1 mm "
        "[\N{MINUS SIGN}5.0, \N{MINUS SIGN}3.2], p_holm 3e-9, n = 50"
    )
    assert report_wording.paired_sentence(record) == expected
    flipped = record | {"a": "mpc", "b": "parallel", "median_diff": 0.0041, "ci95": [0.0032, 0.005]}
    assert report_wording.paired_sentence(flipped) == expected
    same = record | {"median_diff": 0.0001, "ci95": [-0.0002, 0.0003], "p_holm": 0.41}
    assert report_wording.paired_sentence(same) == (
        "no significant difference between parallel and mpc on figure8 rmse_m: median 0.10 mm "
        "[\N{MINUS SIGN}0.20, 0.30], p_holm 0.41, n = 50"
    )
    time = record | {"metric": "recovery_time_s", "median_diff": -0.25, "ci95": [-0.3, -0.2]}
    assert "median \N{MINUS SIGN}0.25 s [" in report_wording.paired_sentence(time)
    none = record | {"n": 0, "median_diff": None, "ci95": None, "p": None, "p_holm": None}
    assert "not compared" in report_wording.paired_sentence(none)


def test_number_formats():
    assert report_wording.format_p(3e-9) == "3e-9"
    assert report_wording.format_p(0.0412) == "0.041"
    assert report_wording.format_p(1.0) == "1"
    assert report_wording.format_level(2.0) == "2" and report_wording.format_level(1.25) == "1.25"
    assert report_wording.display_unit("max_error_m") == (1000.0, "mm")
    assert report_wording.display_unit("recovery_time_s") == (1.0, "s")
    assert report_wording.format_numbers([12.3, None]) == ["12.3", "n/a"]
