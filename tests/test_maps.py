"""Operating maps and the HDF5 map file: conservation, limits, round trip, readers."""

import subprocess
import sys

import h5py
import numpy as np
import pytest
import xarray as xr

from maps import io as map_io
from maps.io import MapFileError, read_map_file, write_map_file
from maps.schema import ENVELOPE_FIELDS, GRID_FIELDS

from .conftest import ROOT


@pytest.fixture(scope="module")
def maps(seed_result):
    return seed_result.maps


@pytest.fixture(scope="module")
def map_path(tmp_path_factory, maps, seed_spec_text):
    return write_map_file(tmp_path_factory.mktemp("maps") / "maps.h5", maps, seed_spec_text, "test")


def _mesh(maps):
    return np.meshgrid(maps.speed, maps.torque, indexing="ij")


def test_power_balance_at_every_feasible_point(maps):
    """V_DC i_dc = P_mech + P_copper + P_iron + P_magnet to 1e-9 (relative to the largest
    term), and p_loss is exactly the sum of its components (schema 1.1)."""
    W, T = _mesh(maps)
    g, f = maps.grid, maps.feasible
    losses = g["p_copper"] + g["p_iron"] + g["p_magnet"]
    assert np.nanmax(g["p_magnet"]) > 0  # the seed example models the magnet loss
    np.testing.assert_allclose(g["p_loss"][f], losses[f], rtol=1e-12)
    lhs = maps.machine["V_dc"] * g["i_dc"]
    rhs = T * W + losses
    scale = np.maximum.reduce([abs(lhs), abs(T * W), losses])
    assert f.sum() > 0.3 * f.size
    assert np.all(np.abs(lhs - rhs)[f] <= 1e-9 * scale[f])
    assert np.all(np.isnan(g["i_dc"][~f]))


def test_efficiency_and_current_limits(maps):
    W, T = _mesh(maps)
    g, f = maps.grid, maps.feasible
    eta = g["efficiency"]
    defined = np.isfinite(eta)
    assert np.all((eta[defined] > 0) & (eta[defined] <= 1))
    # undefined only at standstill, at zero torque, or where the losses exceed the braking power
    p_el = maps.machine["V_dc"] * g["i_dc"]
    undefined = f & ~defined
    assert np.all((W[undefined] == 0) | (T[undefined] == 0) | ((T[undefined] < 0) & (p_el[undefined] >= 0)))
    assert np.nanmax(np.hypot(g["i_d"], g["i_q"])) <= maps.machine["I_peak_max"] * (1 + 1e-9)
    # the continuous envelope lies inside the peak one
    kp, kc = maps.envelope_row(maps.current_density_peak), maps.envelope_row(maps.current_density_continuous)
    tp, tc = maps.envelope["torque_max"][kp], np.nan_to_num(maps.envelope["torque_max"][kc])
    assert np.all(tc <= tp + 1e-9)
    # every grid point inside the peak envelope is feasible and none outside
    inside = (T <= maps.envelope["torque_max"][kp][:, None] * (1 - 1e-3)) & (T >= maps.envelope["torque_min"][kp][:, None] * (1 - 1e-3))
    assert np.all(f[inside])


def test_envelope_grows_with_current_density(maps):
    """More current never gives less torque: where a lower current density has an envelope,
    every higher one has one at least as large (motoring and generating)."""
    for name, sign in (("torque_max", 1), ("torque_min", -1)):
        t = sign * maps.envelope[name]
        lo, hi = t[:-1], t[1:]
        assert np.all(np.isfinite(hi[np.isfinite(lo)]))
        both = np.isfinite(lo)
        assert np.all(hi[both] >= lo[both] - 1e-9)
    assert maps.current_density[0] == pytest.approx(0.5) and maps.current_density[-1] == pytest.approx(20)


def test_round_trip(map_path, maps):
    back = read_map_file(map_path).to_operating_maps()
    np.testing.assert_array_equal(back.speed, maps.speed)
    np.testing.assert_array_equal(back.torque, maps.torque)
    np.testing.assert_array_equal(back.feasible, maps.feasible)
    for name in GRID_FIELDS:
        np.testing.assert_array_equal(back.grid[name], maps.grid[name])
    for name in ENVELOPE_FIELDS:
        np.testing.assert_array_equal(back.envelope[name], maps.envelope[name])
    for k, v in maps.machine.items():
        if v is not None:
            assert back.machine[k] == v


def test_opens_with_h5py_alone(map_path):
    with h5py.File(map_path, "r") as f:
        assert f.attrs["schema"] == "pmsm-maps" and f.attrs["schema_version"] == "1.2"
        assert "spec_yaml" in f.attrs and len(f.attrs["spec_sha256"]) == 64
        for name in ("created", "generator"):
            assert f.attrs[name]

        def check(name, obj):
            if isinstance(obj, h5py.Dataset):
                assert "units" in obj.attrs and "long_name" in obj.attrs, name

        f.visititems(check)
        assert f["grid/i_dc"].dims[0][0].name == "/grid/speed"
        assert f["grid/i_dc"].dims[1][0].name == "/grid/torque"
        assert f["grid/feasible"].dtype == bool
        for k in ("pole_pairs", "R_s", "L_d", "L_q", "psi_m", "V_dc", "modulation", "V_phase_peak_max", "I_peak_max", "J_max", "mass", "inertia"):
            assert k in f["machine"].attrs, k


def test_opens_with_xarray(map_path, maps):
    ds = xr.open_dataset(map_path, engine="h5netcdf", group="grid")
    assert ds["i_dc"].dims == ("speed", "torque")
    np.testing.assert_array_equal(ds["torque"].values, maps.torque)
    assert ds["i_dc"].attrs["units"] == "A"
    env = xr.open_dataset(map_path, engine="h5netcdf", group="envelope")
    assert env["torque_max"].dims == ("current_density", "speed")


def test_crashed_writer_leaves_no_file(tmp_path, maps, monkeypatch):
    target = tmp_path / "maps.h5"
    calls = {"n": 0}
    original = map_io._dataset

    def dying(*args, **kw):
        calls["n"] += 1
        if calls["n"] == 10:
            raise KeyboardInterrupt("killed")
        return original(*args, **kw)

    monkeypatch.setattr(map_io, "_dataset", dying)
    with pytest.raises(KeyboardInterrupt):
        write_map_file(target, maps)
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_reader_interpolates_the_grid(map_path, maps):
    r = read_map_file(map_path)
    W, T = _mesh(maps)
    f = maps.feasible
    np.testing.assert_allclose(r.i_dc(W[f], T[f]), maps.grid["i_dc"][f], rtol=1e-12, atol=1e-9)
    kp = maps.envelope_row(maps.current_density_peak)
    np.testing.assert_allclose(r.torque_max(maps.envelope_speed), maps.envelope["torque_max"][kp], rtol=1e-12)
    assert np.isnan(r.i_dc(100.0, 1.5 * r.torque_max(100.0)))
    assert np.isnan(r.torque_max(2 * maps.speed[-1]))


def test_inverse_dc_current_map(map_path):
    """max_torque_for_dc_current is the inverse of i_dc along torque (seed 4.3.1): the DC
    current at the returned torque equals the limit where the limit binds (1 %: two linear
    interpolations on a 201 x 257 table); where even zero torque draws more than the limit
    (the no-load loss at high speed, magnet loss included) no torque meets it: 0."""
    r = read_map_file(map_path)
    speed = np.linspace(50, 0.9 * r.speed[-1], 30)
    for lim in (50.0, 200.0, 400.0):
        t = r.max_torque_for_dc_current(speed, lim)
        # (a no-load current within 1 % of the limit is a tie: the inverse is two linear
        # interpolations, 1 %; the seed machine's no-load current at 838 rad/s is 50.2 A)
        unreachable = r.i_dc(speed, 0.0) > lim * 1.01
        np.testing.assert_array_equal(t[unreachable], 0.0)
        unreachable = r.i_dc(speed, 0.0) > lim
        binds = (r.i_dc(speed, r.torque_max(speed) * (1 - 1e-9)) > lim * 1.01) & ~unreachable
        assert binds.any()
        free = ~binds & ~unreachable
        np.testing.assert_allclose(t[free], r.torque_max(speed[free]), rtol=2e-2)
        np.testing.assert_allclose(r.i_dc(speed[binds], t[binds]), lim, rtol=0.01)
        assert np.all(r.i_dc(speed[~unreachable], t[~unreachable]) <= lim * 1.01)
    t = r.min_torque_for_dc_current(speed, -200.0)
    binds = r.i_dc(speed, r.torque_min(speed) * (1 - 1e-9)) < -200.0 * 1.01
    np.testing.assert_allclose(r.i_dc(speed[binds], t[binds]), -200.0, rtol=0.01)
    # no limit gives the envelope, to the linear interpolation of the inverse between grid speeds
    np.testing.assert_allclose(r.max_torque_for_dc_current(speed, 1e6), r.torque_max(speed), rtol=2e-3)
    np.testing.assert_allclose(r.min_torque_for_dc_current(speed, -1e6), r.torque_min(speed), rtol=2e-3)


def test_reader_rejects_other_files(tmp_path):
    p = tmp_path / "other.h5"
    with h5py.File(p, "w") as f:
        f.attrs["schema"] = "something-else"
    with pytest.raises(MapFileError, match="schema"):
        read_map_file(p)
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(MapFileError, match="not an HDF5 file"):
        read_map_file(tmp_path / "text.h5")
    # a folder, and a broken file: one line each (h5py's own message spans several)
    for bad in (tmp_path, tmp_path / "broken.h5"):
        if bad.suffix:
            bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
        with pytest.raises(MapFileError) as e:
            read_map_file(bad)
        assert "\n" not in str(e.value) and len(str(e.value)) < 400


def test_vehicle_side_does_not_import_the_motor_side():
    """The map file is the only door: reading it must not pull in motor_design."""
    code = "import sys, maps.io, p4base.cycles; print(any(m.startswith('motor_design') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"


def test_regression_generating_inverse_holds_between_zero_and_the_bound(map_path):
    """Regression (review): at low speed i_dc is not monotonic in the braking torque, and the
    bound jumped to the envelope although torques in between broke the limit. Every torque
    between zero and the returned bound must keep i_dc >= the limit (to the table's
    interpolation, 2 % of the limit)."""
    r = read_map_file(map_path)
    rng = np.random.default_rng(3)
    for speed, lim in zip(rng.uniform(0, r.speed[-1], 40), rng.uniform(-400, -2, 40)):
        t = float(np.asarray(r.min_torque_for_dc_current(speed, lim)).ravel()[0])
        between = np.linspace(t, 0, 50)
        assert np.all(r.i_dc(speed, between) >= lim - 0.02 * abs(lim) - 0.5), (speed, lim, t)


def test_thermal_group_opens_with_xarray(seed_result, tmp_path):
    """Regression (review): /thermal borrowed the dimension scales of /grid, which xarray
    cannot follow; it has its own now."""
    p = write_map_file(tmp_path / "m.h5", seed_result.maps)
    ds = xr.open_dataset(p, engine="h5netcdf", group="thermal/winding", phony_dims="sort")
    assert ds["K"].dims == ("speed", "torque")
    r = read_map_file(p)
    K, tau = r.thermal_K_tau("winding", 100.0, 10.0)
    assert np.ndim(K) == 0 and K > 0 and tau > 0
    # issue 14, item 8: /thermal itself opened with xarray's phony dimensions (and a warning)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        top = xr.open_dataset(p, engine="h5netcdf", group="thermal", phony_dims="sort")
    assert top["points"].dims == ("point", "quantity")
    assert not any(d.startswith("phony") for d in top.sizes)
    np.testing.assert_array_equal(r.thermal.points, seed_result.maps.thermal.points)


def test_regression_zero_torque_column_is_exact(maps):
    """Regression: linspace(-T, T, 201) put the middle point at -1e-15 N m, so the inverse DC
    map lost its zero-torque start and returned 0 N m for limits it could meet."""
    assert 0.0 in maps.torque


def _hand_map(tmp_path):
    """A 3 x 7 map written by hand through the writer: torque -30..30 N m in 10 N m steps,
    speeds 0, 100, 200 rad/s, the envelope +-30 N m everywhere, i_dc [A] per row:

        0 rad/s    9   4   1   0   1   4   9     copper loss only (T^2 / 100 at the nodes)
        100 rad/s -30 -50 -40  0  50  40 100     NOT monotone: a dip on each side
        200 rad/s -60 -40 -20  0  20  40  60     linear
    """
    from maps.schema import OperatingMaps

    speed = np.array([0.0, 100.0, 200.0])
    torque = np.array([-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0])
    i_dc = np.array([[9.0, 4.0, 1.0, 0.0, 1.0, 4.0, 9.0],
                     [-30.0, -50.0, -40.0, 0.0, 50.0, 40.0, 100.0],
                     [-60.0, -40.0, -20.0, 0.0, 20.0, 40.0, 60.0]])  # fmt: skip
    grid = {name: np.zeros(i_dc.shape) for name in GRID_FIELDS}  # a valid file (maps.validate): finite where feasible
    grid["efficiency"] = np.full(i_dc.shape, np.nan)  # undefined is allowed
    grid["i_dc"] = i_dc
    envelope = {name: np.zeros((1, 3)) for name in ENVELOPE_FIELDS}
    envelope["torque_max"][:] = 30.0
    envelope["torque_min"][:] = -30.0
    maps = OperatingMaps(speed=speed, torque=torque, grid=grid, feasible=np.ones(i_dc.shape, bool),
                         envelope_speed=speed, current_density=np.array([20.0]), envelope=envelope,
                         machine={"V_dc": 48.0, "pole_pairs": 2}, current_density_peak=20.0, current_density_continuous=6.0)  # fmt: skip
    return read_map_file(write_map_file(tmp_path / "hand.h5", maps))


def test_inverse_dc_current_map_of_a_hand_built_map(tmp_path):
    """The inverse DC-current map (seed 4.3.1) on a map worked on paper (see _hand_map). The
    bound is the torque up to which EVERY torque from zero keeps the current within the
    limit, which is what the capability block needs (it clips the request to the bound).

    Generating at 100 rad/s, from 0 towards -30 N m the current goes 0, -40, -50, -30 A:
      limit -35 A: first segment, i = 4 T: -8.75 N m;
      limit -45 A: second segment, from -40 A at -10 N m to -50 A at -20 N m: -15 N m (the
        current is back above -45 A at -30 N m, but -20 N m breaks the limit on the way:
        the pointwise answer -30 N m would be wrong);
      limit -55 A: never reached: the envelope, -30 N m.
    Generating at 200 rad/s, limit -30 A: i = 2 T: -15 N m. At standstill braking draws
    current (copper loss), so no charge limit binds: the envelope.
    Motoring at 0 rad/s, limit 2 A: between 1 A (10 N m) and 4 A (20 N m): 13.333 N m; at
    100 rad/s, limit 45 A: 9 N m; at 200 rad/s, limit 30 A: 15 N m; a limit above the
    envelope's 100 A: the envelope, 30 N m.

    The speeds are grid speeds and each limit lies, with its neighbouring levels of the
    inverse table (1025 levels over the current range: 0.098 A and 0.059 A apart), on one
    straight piece of the current, so the inverse is exact to rounding: 1e-9."""
    r = _hand_map(tmp_path)
    for speed, lim, expect in ((100.0, -35.0, -8.75), (100.0, -45.0, -15.0), (100.0, -55.0, -30.0),
                               (200.0, -30.0, -15.0), (0.0, -5.0, -30.0)):  # fmt: skip
        assert float(r.min_torque_for_dc_current(speed, lim)) == pytest.approx(expect, rel=1e-9), (speed, lim)
    for speed, lim, expect in ((0.0, 2.0, 40.0 / 3.0), (100.0, 45.0, 9.0), (200.0, 30.0, 15.0), (100.0, 150.0, 30.0)):
        assert float(r.max_torque_for_dc_current(speed, lim)) == pytest.approx(expect, rel=1e-9), (speed, lim)
    # above the motoring dip (limit 60 A at 100 rad/s) the exact bound is 23.333 N m (40 A at
    # 20 N m rising to 100 A at 30 N m); the reader takes the running maximum on the grid
    # nodes (50, 50, 100 A), which is conservative within that one cell: the bound must keep
    # every torque below it within the limit and lie in the cell
    t = float(r.max_torque_for_dc_current(100.0, 60.0))
    assert 20.0 <= t <= 70.0 / 3.0 + 1e-9
    assert np.all(r.i_dc(100.0, np.linspace(0.0, t, 301)) <= 60.0 + 1e-9)


def _first_crossing(r, speed, limits, sign):
    """Brute force, without the inverse: for each limit the largest torque t (towards the
    envelope: sign +1 motoring, -1 generating) such that every torque between 0 and t keeps
    i_dc <= limit (motoring) or >= limit (generating). Scans the grid's own torques plus a
    fine axis with the reader's i_dc (bilinear: straight between grid torques at a grid
    speed, so no crossing hides between the scanned points), then bisects the first
    violated interval to 1e-12 N m."""
    env = float(r.torque_max(speed) if sign > 0 else r.torque_min(speed)) * (1 - 1e-9)
    grid_t = r.torque[(r.torque * sign > 0) & (np.abs(r.torque) < abs(env))]
    T = np.union1d(np.linspace(0.0, env, 2001), grid_t)
    T = T[np.argsort(np.abs(T))]
    i = r.i_dc(speed, T)
    out = np.empty(len(limits))
    for n, lim in enumerate(limits):
        bad = np.flatnonzero(sign * (i - lim) > 0)
        if bad.size == 0:
            out[n] = env
            continue
        if bad[0] == 0:
            out[n] = 0.0
            continue
        a, b = T[bad[0] - 1], T[bad[0]]
        while abs(b - a) > 1e-12:
            m = 0.5 * (a + b)
            if sign * (float(r.i_dc(speed, m)) - lim) > 0:
                b = m
            else:
                a = m
        out[n] = a
    return out


def test_inverse_dc_current_map_against_brute_force(map_path):
    """max/min_torque_for_dc_current on the seed machine's map against the brute force of
    _first_crossing, at grid speeds (all the low speeds, where braking at first draws less
    and then more current as the copper loss wins, and every 12th above) and limits of
    2-600 A each way.

    The inverse is a table over 1025 current levels from zero to the map's extreme DC
    current (d = 0.71 A apart), interpolated linearly between them. Two checks:

    * at its levels the table is the true bound, so at any limit it is the straight line
      between the brute-force bounds at the two levels around it, to 2e-3 N m (bisection
      and rounding; the line itself departs from the true bound by 0.15 N m at standstill
      near zero current, where the bound ~ sqrt(i), and by tens of N m where a braking
      row's current minimum falls between two levels and the true bound jumps to the
      envelope: the table's resolution in current);
    * whatever the shape, it lies between the true bounds for limits one level step
      tighter and one step looser (1e-6 N m): the current is resolved to d.

    A bound that jumps to the envelope past a dip is off by tens of N m at limits far from
    any fold."""
    r = read_map_file(map_path)
    i_dc = np.where(r.feasible, r.grid["i_dc"], np.nan)
    levels_up = np.linspace(0.0, np.nanmax(i_dc[:, r.torque >= 0]), 1025)
    levels_down = np.linspace(np.nanmin(i_dc[:, r.torque <= 0]), 0.0, 1025)
    limits = np.geomspace(2.0, 600.0, 10)
    speeds = np.r_[r.speed[:12], r.speed[12:-1:12]]
    checked = total = 0
    for speed in speeds:
        for sign, levels, inverse in ((1, levels_up, r.max_torque_for_dc_current), (-1, levels_down, r.min_torque_for_dc_current)):
            lim = sign * limits
            t = np.array([float(inverse(speed, x)) for x in lim])
            bf = _first_crossing(r, speed, lim, sign)
            k = np.clip(np.searchsorted(levels, lim) - 1, 0, len(levels) - 2)
            lo, hi = levels[k], levels[k + 1]
            w = (lim - lo) / (hi - lo)
            line = (1 - w) * _first_crossing(r, speed, lo, sign) + w * _first_crossing(r, speed, hi, sign)
            # beyond the row's last feasible grid torque, up to the envelope, the table
            # extrapolates the current linearly (MotorMaps._inverse_row) and the brute force,
            # through the grid interpolator, holds it (fill_along_torque): the two disagree, by
            # less than the map's torque step, for limits between the current at that grid
            # point and the extrapolated one at the envelope (the seed machine braking at 1232
            # rad/s: -597.7 A at -29.6 N m, the envelope -30.2 N m; at -600 A the inverse gives
            # -29.75, the brute force the envelope). Those limits are ties.
            k_w = int(np.argmin(np.abs(r.speed - speed)))
            side = (r.torque >= 0) if sign > 0 else (r.torque <= 0)
            ok_t = r.feasible[k_w] & side
            tq, cur = r.torque[ok_t], r.grid["i_dc"][k_w, ok_t]
            if sign < 0:
                tq, cur = tq[::-1], cur[::-1]
            env = float(r.torque_max(speed) if sign > 0 else r.torque_min(speed))
            slope = (cur[-1] - cur[-2]) / (tq[-1] - tq[-2])
            ends = sorted((cur[-1], cur[-1] + slope * (env - tq[-1])))
            inside = ~((lim >= ends[0]) & (lim <= ends[1]))
            bad = inside & (np.abs(t - line) > 2e-3)
            assert not bad.any(), (speed, sign, lim[bad], t[bad], line[bad], bf[bad])
            d = levels[1] - levels[0]
            tight, loose = _first_crossing(r, speed, lim - sign * d, sign), _first_crossing(r, speed, lim + sign * d, sign)
            bad = inside & ((sign * t < sign * tight - 1e-6) | (sign * t > sign * loose + 1e-6))
            assert not bad.any(), (speed, sign, lim[bad], t[bad], tight[bad], loose[bad])
            checked, total = checked + int(inside.sum()), total + inside.size
    assert checked >= total - 4, (checked, total)  # the ties are a few points, not the test


def test_regression_magnet_loss_is_in_the_file_and_the_dc_current(seed_map_path, maps):
    """Schema 1.0 files had no magnet loss: the thermal K was identified per watt of copper +
    iron + magnet but the car fed it copper + iron (about 40 % low at the median point), and
    i_dc and the efficiency left it out. At 2555 rpm and 36 N m the total is about 385 W,
    not the 361 W of copper and iron alone (the segmented magnets' 24 W of the shipped spec;
    one block per pole: 85 W)."""
    mm = read_map_file(seed_map_path)
    assert mm.schema_version == "1.2"
    assert mm.loss_components == ("p_copper", "p_iron", "p_magnet")
    assert mm.thermal_loss_basis == ("p_copper", "p_iron", "p_magnet")
    w, t = 2555 * np.pi / 30, 36.0
    parts = [float(getattr(mm, k)(w, t)) for k in ("p_copper", "p_iron", "p_magnet")]
    assert parts[2] > 10.0
    assert float(mm.losses(w, t)) == pytest.approx(sum(parts), rel=1e-9)
    # the DC power is the shaft power plus every loss (bilinear interpolation of a smooth map: 0.5 %)
    assert float(mm.i_dc(w, t)) * mm.machine["V_dc"] == pytest.approx(w * t + sum(parts), rel=5e-3)
    # what the car's thermal model multiplies K by is that total
    tables = mm.lookup_tables()
    k = int(np.argmin(np.abs(mm.speed - w)))
    row = np.where(mm.feasible[k], mm.grid["p_copper"][k] + mm.grid["p_iron"][k] + mm.grid["p_magnet"][k], np.nan)
    np.testing.assert_allclose(tables["p_thermal"][k][mm.feasible[k]], row[mm.feasible[k]], rtol=1e-12)


def test_electromagnetic_envelope_is_shaft_torque_plus_iron_drag(maps):
    """/envelope/torque_em_max (1.1) can be checked from /machine alone: at every speed below
    base speed the peak row's T_em is 3/2 p psi_m i_max for this SPM (L_d = L_q), and the shaft
    torque is T_em less the iron drag (0 at standstill)."""
    m = maps.machine
    kp = maps.envelope_row(maps.current_density_peak)
    t_em = maps.envelope["torque_em_max"][kp]
    assert m["L_d"] == pytest.approx(m["L_q"], rel=1e-12)
    assert t_em[0] == pytest.approx(1.5 * m["pole_pairs"] * m["psi_m"] * m["I_peak_max"], rel=1e-6)
    assert maps.envelope["torque_max"][kp][0] == pytest.approx(t_em[0], rel=1e-9)
    ok = np.isfinite(t_em)
    assert np.all(maps.envelope["torque_max"][kp][ok] <= t_em[ok] + 1e-9)
    # generating, the drag adds to the braking: the shaft torque is the more negative
    ok = np.isfinite(maps.envelope["torque_em_min"][kp])
    assert np.all(maps.envelope["torque_min"][kp][ok] <= maps.envelope["torque_em_min"][kp][ok] + 1e-9)


def test_a_schema_1_0_file_stays_readable(seed_map_path, tmp_path):
    """A 1.0 file (no p_magnet, no em limits, no loss_basis) reads with zero magnet loss and
    the thermal basis of what its p_loss held, copper + iron."""
    import shutil

    import h5py

    old = tmp_path / "old.h5"
    shutil.copy(seed_map_path, old)
    with h5py.File(old, "r+") as f:
        f.attrs["schema_version"] = "1.0"
        del f["grid/p_magnet"], f["envelope/torque_em_max"], f["envelope/torque_em_min"]
        del f["grid/p_loss"].attrs["components"], f["thermal"].attrs["loss_basis"]
    mm = read_map_file(old)
    assert mm.loss_components == ("p_copper", "p_iron") and mm.thermal_loss_basis == ("p_copper", "p_iron")
    assert np.all(mm.grid["p_magnet"][mm.feasible] == 0.0)
    assert np.all(np.isnan(mm.envelope["torque_em_max"]))
    w, t = 2555 * np.pi / 30, 36.0
    assert float(mm.lookup_tables()["p_thermal"][50, 120]) == pytest.approx(
        float(mm.grid["p_copper"][50, 120] + mm.grid["p_iron"][50, 120]), rel=1e-12)  # fmt: skip
    assert np.isfinite(mm.i_dc(w, t))


def test_regression_efficiency_of_a_lossless_machine_is_one():
    """The efficiency divided by the requested torque rather than the solved one, so a
    lossless machine showed values slightly above 1. Now it is the solved point's shaft power
    over the electrical power: exactly 1 with R_s = 0 and no iron."""
    from motor_design.field_weakening import DQMachine
    from motor_design.operating_maps import build_maps

    m = DQMachine(pole_pairs=2, R_s=0.0, L_d=30e-6, L_q=30e-6, psi_m=0.012, V_max=19.6, i_max=400.0,
                  current_density_max=20e6, speed_max=1500.0)  # fmt: skip
    mp = build_maps(m, 48.0, [10e6], 10e6, n_speed=41, n_torque=41)
    eta = mp.grid["efficiency"][np.isfinite(mp.grid["efficiency"])]
    assert eta.size > 100
    assert np.all(eta <= 1.0) and np.all(eta >= 1.0 - 1e-12)
