"""Driving cycles against seed Table 3.1 and the regulation NEDC."""

import numpy as np
import pytest

from p4base.cycles import available_cycles, cycle_statistics, load_cycle

# Seed Table 3.1: duration s, distance km, mean km/h, max km/h, min and max m/s^2.
TABLE_3_1 = {
    "wltc_seed_variant": (1800, 23.26, 46.5, 131.3, -1.5, 1.75),
    "ftp75": (1874, 17.77, 34.13, 91.24, -1.47, 1.47),
    "artemis": (2076, 22.14, 38.4, 111.5, -4.08, 2.86),
}


@pytest.mark.parametrize("name", sorted(TABLE_3_1))
def test_table_3_1_reproduced(name):
    """Within 0.5 %: the table rounds to 3-4 digits; the largest gaps are FTP-75's
    accelerations (1.4753 in the trace, printed 1.47: 0.36 %) and the Artemis duration (the
    seed counts 994 + 1082 samples, 2076, where the joined trace lasts 2074 s: 0.10 %)."""
    s = cycle_statistics(load_cycle(name))
    ours = (s.duration, s.distance / 1e3, s.mean_speed * 3.6, s.max_speed * 3.6, s.min_acceleration, s.max_acceleration)
    np.testing.assert_allclose(ours, TABLE_3_1[name], rtol=5e-3)


def test_nedc_matches_the_regulation_not_the_seed_row():
    """UNECE R83 NEDC: 4 ECE cycles of 1.013 km and an EUDC of 6.955 km (11.007 km),
    120 km/h top speed, 0-15 km/h in 4 s (1.04 m/s^2) and the final EUDC stop at
    -1.39 m/s^2. The 1 Hz file with integer km/h rounds the accelerations (1.06, -1.39),
    hence 2 %; its distance is 0.7 % short of the nominal, hence 1 %. The seed's row
    (10.69 km, -0.84 / 0.77 m/s^2) is an error (seed guide) and must not be matched."""
    s = cycle_statistics(load_cycle("nedc"))
    assert s.max_speed * 3.6 == pytest.approx(120.0, abs=1e-9)
    assert s.distance / 1e3 == pytest.approx(11.007, rel=1e-2)
    assert s.max_acceleration == pytest.approx(1.04, rel=2e-2)
    assert s.min_acceleration == pytest.approx(-1.39, rel=2e-2)
    assert abs(s.distance / 1e3 / 10.69 - 1) > 0.02
    assert abs(s.min_acceleration / -0.84 - 1) > 0.3


def test_ftp75_is_udds_plus_its_first_505_s():
    udds, ftp = load_cycle("udds"), load_cycle("ftp75")
    n = len(udds.time)
    np.testing.assert_array_equal(ftp.speed[:n], udds.speed)
    np.testing.assert_array_equal(ftp.speed[n:], udds.speed[1:506])
    assert np.all(np.diff(ftp.time) == 1.0)


@pytest.mark.parametrize("name", available_cycles())
def test_every_cycle_loads_with_its_source(name):
    c = load_cycle(name)
    assert c.source
    assert np.all(np.diff(c.time) > 0) and np.all(c.speed >= 0)
    assert c.speed[0] == 0.0 and c.speed[-1] == 0.0


def test_user_cycle_csv(tmp_path):
    p = tmp_path / "mine.csv"
    p.write_text("# my own trace\ntime_s,speed_kmh\n0,0\n1,3.6\n2,7.2\n3,0\n")
    c = load_cycle(p)
    assert c.source == "my own trace"
    assert c.distance == pytest.approx(0.5 + 1.5 + 1.0)


@pytest.mark.parametrize(
    "body, message",
    [
        ("time_s,speed\n0,0\n1,1\n", "header"),
        ("time_s,speed_kmh\n0,0\n0,1\n", "increase strictly"),
        ("time_s,speed_kmh\n0,0\n1,-1\n", "finite, 0 to 500"),
        ("time_s,speed_kmh\n0,0\n1,abc\n", "not a number"),
    ],
)
def test_bad_user_cycle_names_the_row(tmp_path, body, message):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(ValueError, match=message):
        load_cycle(p)
