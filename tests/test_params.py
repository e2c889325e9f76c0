import math
import tomllib

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.params import Bench
from pneumadrive.units import parse_quantity


def test_default_bench_values(bench):
    assert bench.load.mass == 17.0
    assert bench.supply.supply_pressure == 7e5
    assert bench.air.polytropic_index == 1.2
    assert math.isclose(bench.cylinder.area_p, 5.027e-3, rel_tol=1e-3)
    assert math.isclose(bench.cylinder.area_p - bench.cylinder.area_n, 4.909e-4, rel_tol=1e-3)
    # F_ext = P_atm (S_P - S_N)
    assert math.isclose(bench.external_force, 1e5 * 4.909e-4, rel_tol=1e-3)


def test_every_default_says_where_it_comes_from():
    from importlib import resources
    text = (resources.files("pneumadrive") / "data" / "bench.toml").read_text()
    for line in text.splitlines():
        if "=" in line and not line.lstrip().startswith("#"):
            comment = line.partition("#")[2]
            assert any(w in comment for w in ("paper", "reconstruction", "physics")), line


def test_toml_round_trip(bench, tmp_path):
    path = tmp_path / "b.toml"
    bench.to_toml(path)
    again = Bench.from_toml(path)
    assert again == bench


def test_units_are_converted():
    assert parse_quantity("x", "80 mm", "m") == pytest.approx(0.08)
    assert parse_quantity("x", "7 bar", "Pa") == pytest.approx(7e5)
    assert parse_quantity("x", 3, "Pa") == 3.0
    assert parse_quantity("x", "2 %", "1") == pytest.approx(0.02)


def _data(bench):
    return tomllib.loads(bench.to_toml())


@pytest.mark.parametrize("section,key,value,words", [
    ("load", "mass", 0.0, ["load.mass", "0", "(0, 100000]"]),
    ("load", "mass", -3.0, ["load.mass", "-3", "kg"]),
    ("cylinder", "stroke", 0.0, ["cylinder.stroke", "(0, 10]", "m"]),
    ("cylinder", "dead_volume_p", "0 m^3", ["cylinder.dead_volume_p", "(0, 1]"]),
    ("cylinder", "dead_volume_n", -1e-4, ["cylinder.dead_volume_n"]),
    ("flow", "critical_ratio", 1.0, ["flow.critical_ratio", "(0, 1)"]),
    ("flow", "critical_ratio", 0.0, ["flow.critical_ratio", "(0, 1)"]),
    ("friction", "static_force_pos", "50 N", ["friction.static_force_pos", "50",
                                               "coulomb_force_pos = 70", "[70, 1e+06]"]),
    ("friction", "static_force_neg", 10.0, ["friction.static_force_neg", "coulomb_force_neg"]),
    ("supply", "supply_pressure", "1 bar", ["supply.supply_pressure", "100000",
                                             "exhaust_pressure"]),
    ("air", "polytropic_index", 1.6, ["air.polytropic_index", "[1, 1.4]"]),
    ("valve", "bandwidth", "200 km", ["valve.bandwidth", "'km'", "Hz"]),
    ("load", "mass", "heavy", ["load.mass", "'heavy'", "<number> <unit>"]),
    ("load", "mass", True, ["load.mass", "boolean"]),
    ("load", "mass", [17], ["load.mass", "expected a number"]),
    ("cylinder", "rod_diameter", "90 mm", ["cylinder.rod_diameter", "bore"]),
])
def test_bad_values_are_refused_naming_field_value_range(bench, section, key, value, words):
    data = _data(bench)
    data[section][key] = value
    with pytest.raises(pn.ParameterError) as err:
        Bench.from_dict(data)
    message = str(err.value)
    assert "\n" not in message
    for w in words:
        assert w in message, (w, message)


def test_unknown_and_missing_keys(bench):
    data = _data(bench)
    data["load"]["masss"] = 17
    with pytest.raises(pn.ParameterError, match=r"load\.masss: unknown parameter; allowed: mass"):
        Bench.from_dict(data)
    data = _data(bench)
    del data["friction"]["stribeck_constant"]
    with pytest.raises(pn.ParameterError, match=r"friction\.stribeck_constant: missing value"):
        Bench.from_dict(data)
    data = _data(bench)
    del data["air"]
    with pytest.raises(pn.ParameterError, match=r"\[air\]: missing section"):
        Bench.from_dict(data)
    data = _data(bench)
    data["pump"] = {}
    with pytest.raises(pn.ParameterError, match=r"\[pump\]: unknown section"):
        Bench.from_dict(data)


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[load\nmass = 3\n")
    with pytest.raises(pn.ParameterError, match="bad.toml: not valid TOML"):
        Bench.from_toml(bad)
    with pytest.raises(pn.ParameterError, match="missing.toml: cannot read"):
        Bench.from_toml(tmp_path / "missing.toml")


def test_replace_validates(bench):
    b = bench.replace(**{"friction.stribeck_constant": 50.0})
    assert b.friction.stribeck_constant == 50.0 and bench.friction.stribeck_constant == 100.0
    with pytest.raises(pn.ParameterError, match="load.mass"):
        bench.replace(**{"load.mass": -1.0})
    with pytest.raises(pn.ParameterError, match="load.weight: unknown"):
        bench.replace(**{"load.weight": 1.0})


def test_imperial_and_catalogue_units_and_gauge_pressures(tmp_path):
    """Units outside the built-in table go through pint; a gauge pressure is relative to
    the bench's own atmosphere."""
    pytest.importorskip("pint")
    text = Bench.to_toml(pn.default_bench())
    text = text.replace('supply_pressure = "700000.0 Pa"', 'supply_pressure = "101.5 psi"')
    text = text.replace('bore = "0.08 m"', 'bore = "3.15 in"')
    text = text.replace('max_conductance = "4e-08 m^3/(s Pa)"',
                        'max_conductance = "4 dm^3/(s bar)"')
    text = text.replace('mass = "17.0 kg"', 'mass = "17kg"')
    path = tmp_path / "imperial.toml"
    path.write_text(text)
    bench = Bench.from_toml(path)
    assert bench.supply.supply_pressure == pytest.approx(699817.865, rel=1e-9)
    assert bench.cylinder.bore == pytest.approx(0.08001, rel=1e-12)
    assert bench.flow.max_conductance == pytest.approx(4e-8, rel=1e-12)
    assert bench.load.mass == 17.0
    r = pn.simulate(bench, np.zeros((50, 2)))
    assert np.all(np.isfinite(r["p_P"]))
    b = pn.default_bench()
    assert b.replace(**{"supply.supply_pressure": "7 barg"}).supply.supply_pressure == 8e5
    assert b.replace(**{"supply.supply_pressure": "7 bar(g)",
                        "supply.atmospheric_pressure": "0.95 bar"}).supply.supply_pressure == 7.95e5
    assert b.replace(**{"supply.supply_temperature": "20 degC"}).supply.supply_temperature == \
        pytest.approx(293.15)
    with pytest.raises(pn.ParameterError, match=r"cylinder.bore = '3 N': cannot read 'N' as a unit of m"):
        b.replace(**{"cylinder.bore": "3 N"})
