"""Constants files: parsing (keyword, old, mixed), validation, effective values.

The independent truth is AUTO-07p itself: its c. files and the b. headers in
which it printed the values it actually ran with.
"""
from __future__ import annotations

import re
import sys

import pytest

from abhv_auto.engine.constants import (DEFAULTS, HUGE, KEYS, Constants, effective,
                                 parse_constants, parse_constants_runs, parse_number,
                                 parse_spec, ty_code, ty_name)
from abhv_auto.engine.errors import AbhvAutoError, ConstantsError

C_FILES = ["ab/c.ab.1", "ab/c.ab.1old", "ab/c.ab.2", "ab/c.ab.2n100", "ab/c.ab.2n300",
           "ab/c.ab.3", "ab/c.ab.4", "ab8/c.ab8.1", "lor/c.lor.1", "lor/c.lor.2", "pf/c.pf"]

# (c. file, b. file, restart type for ISW=2 loci)
RUNS = [("ab/c.ab.1", "ab/b.ab.1", None), ("ab/c.ab.1old", "ab/b.ab.1old", None),
        ("ab/c.ab.2", "ab/b.ab.2", None), ("ab/c.ab.2n100", "ab/b.ab.2n100", None),
        ("ab/c.ab.3", "ab/b.ab.3", 2), ("ab/c.ab.4", "ab/b.ab.4", 3),
        ("ab8/c.ab8.1", "ab8/b.ab8.1", None), ("lor/c.lor.1", "lor/b.lor.1", None),
        ("lor/c.lor.2", "lor/b.lor.2", None), ("pf/c.pf", "pf/b.pf", None)]


@pytest.mark.parametrize("name", C_FILES)
def test_golden_constants_parse_and_round_trip(examples_dir, name, tmp_path):
    c = parse_constants(examples_dir / name)
    assert len(c) > 0
    assert parse_constants(c.to_text()) == c
    out = tmp_path / "c.out"
    c.write(out)
    assert parse_constants(out) == c


def test_keyword_values_typed(examples_dir):
    c = parse_constants(examples_dir / "ab/c.ab.2")
    assert c["NDIM"] == 2 and c["IPS"] == 2 and c["IRS"] == 4
    assert c["ICP"] == [1, 11]
    assert c["NTST"] == 20 and isinstance(c["NTST"], int)
    assert c["RL1"] == 0.15 and isinstance(c["RL0"], float)
    assert c["EPSS"] == 1e-4 and c["DSMAX"] == 0.5
    assert c["THL"] == {11: 0.0} and c["THU"] == {} and c["UZR"] == {}
    assert c.user_keys[:4] == ["NDIM", "IPS", "IRS", "ILP"]
    c3 = parse_constants(examples_dir / "ab/c.ab.3")
    assert c3["UZSTOP"] == {3: [0.5, 4.0]}
    assert c3["NTST"] == 20 and "NTST" not in c3      # AUTO's default


def test_names(examples_dir):
    c = parse_constants(examples_dir / "lor/c.lor.2")
    assert c["parnames"] == {1: "r", 2: "sigma", 3: "b", 11: "PERIOD"}
    assert c["unames"] == {1: "x", 2: "y", 3: "z"}
    assert c["ICP"] == ["r", "PERIOD"]
    assert c.resolved("ICP") == [1, 11]
    assert c.resolved("THL") == {11: 0.0}
    assert c.resolved("UZSTOP") == {11: 40.0}
    assert c.par_index("sigma") == 2 and c.par_index("PAR(7)") == 7 and c.par_index(5) == 5
    assert c.u_index("z") == 3 and c.u_index("U(2)") == 2
    c1 = parse_constants(examples_dir / "lor/c.lor.1")
    assert c1.resolved("UZR") == {1: 24.0}
    with pytest.raises(ConstantsError, match="Unknown parameter name 'rho'"):
        c.par_index("rho")


def test_old_style_equals_keyword_style(examples_dir):
    old = parse_constants(examples_dir / "ab/c.ab.1old")
    new = parse_constants(examples_dir / "ab/c.ab.1")
    assert "NPAR" not in old and old["NPAR"] == 36          # the old style has no NPAR
    for key in new.user_keys:
        if key != "NPAR":
            assert old[key] == new[key], key
    assert "THL" in old and old["THL"] == {}


def test_old_style_blocks_and_list_directed_reads():
    text = """2 2 4 1          NDIM,IPS,IRS,ILP
2
1 11               ICP(1), ICP(2): the READ of NICP continues on this line
20 4 3 2 1 0 0 0
150 0. 0.15 0. 100.
50 10 2 8 5 3 0
1.e-6 1.e-6 0.0001
0.01 0.005 0.5 1
1                  NTHL
11 0.0
0                  NTHU
3                  NUZR
1 0.12
1 0.13
-3 2.5D0
1 1 0 1
1 3
15 4 3 1 1 0 0 0
100 0. 0.15 0. 100.
100 10 2 8 5 3 0
1.e-6 1.e-6 0.0001
0.01 0.005 0.05 1
0
0
0
"""
    first, second = parse_constants_runs(text)
    assert first["ICP"] == [1, 11] and first["THL"] == {11: 0.0}
    assert first["UZR"] == {1: [0.12, 0.13], -3: 2.5}
    assert effective(first)["UZR"] == [(1, 0.12), (1, 0.13), (-3, 2.5)]
    assert second["NDIM"] == 1 and second["ICP"] == [3] and second["NTST"] == 15
    assert parse_constants(text) == first


def test_mixed_style_keywords_before_old_block(examples_dir):
    old = (examples_dir / "ab/c.ab.1old").read_text()
    c = parse_constants("parnames = {1: 'p1'}\nunames = {1: 'x', 2: 'y'}\n" + old)
    assert c["parnames"] == {1: "p1"} and c["NTST"] == 15 and c["ICP"] == [1]
    assert c.line_of("NTST") == 5


def test_keyword_syntax_details():
    text = ("# comment line\n"
            "NDIM=3,\tIPS =1 IRS= 0 ! trailing comment\n"
            "ICP = ['r',\n       \"PERIOD\"]   # continued list\n"
            "parnames = {1: 'r', 11: 'PERIOD'}, unames = {1: 'x'}\n"
            "UZR = {'r': [1, 2.5D0],\n  -1: 30}\n"
            "SP = ['LP0', 'HB3'] STOP = ['UZ2']\n"
            "DS = -1.0D-02, e = 'my ab'  sv=lor\n")
    c = parse_constants(text)
    assert c["NDIM"] == 3 and c["IPS"] == 1 and c["IRS"] == 0
    assert c["ICP"] == ["r", "PERIOD"] and c.resolved("ICP") == [1, 11]
    assert c["UZR"] == {"r": [1.0, 2.5], -1: 30.0}
    assert c.resolved("UZR") == {1: [1.0, 2.5], -1: 30.0}
    assert c["DS"] == -0.01 and c["e"] == "my ab" and c["sv"] == "lor"
    assert c.line_of("UZR") == 6 and c.line_of("DS") == 9
    assert parse_constants(c.to_text()) == c
    e = effective(c)
    assert e["SP"] == [(2, 0), (3, 3)] and e["STOP"] == [(-4, 2)]
    assert e["UZR"] == [(1, 1.0), (1, 2.5), (-1, 30.0)] and e["NUZR"] == 3


@pytest.mark.parametrize("text, key, line, fragment", [
    ("NDIM=2\nIPS=1\nFOO=3\n", "FOO", 3, "Unknown AUTO constant FOO on line 3"),
    ("NDIM=2, NCOL=9\n", "NCOL", 1, "must be 2..7"),
    ("NCOL=1\n", "NCOL", 1, "must be 2..7"),
    ("NDIM=0\n", "NDIM", 1, "must be >= 1"),
    ("\nDS = abc\n", "DS", 2, "expected a number"),
    ("IPS = 3\n", "IPS", 1, "IPS must be one of"),
    ("NTST = 2.5\n", "NTST", 1, "expected an integer"),
    ("NDIM=2\nICP = [1, 2\nNTST=3\n", "ICP", 2, "unparsable value for ICP: unterminated"),
    ("UZR = {1 2}\n", "UZR", 1, "unparsable value for UZR"),
    ("NDIM 2\n", "NDIM", 1, "expected '=' after NDIM"),
    ("parnames={1:'a'}\nICP=['a', 'b']\n", "ICP", 2, "Unknown parameter name 'b' in ICP"),
    ("unames={1:'x'}\nTHU={'y': 1}\n", "THU", 2, "Unknown state name 'y' in THU"),
    ("SP=['XY1']\n", "SP", 1, "bad entry 'XY1'"),
    ("NDIM=2, IPLT=7\n", "IPLT", 1, "must be -2..6"),
])
def test_errors_name_key_and_line(text, key, line, fragment):
    with pytest.raises(ConstantsError) as info:
        parse_constants(text)
    err = info.value
    assert fragment in str(err)
    assert err.key == key and err.line == line
    assert isinstance(err, AbhvAutoError)


def test_text_or_path(tmp_path):
    assert len(parse_constants("")) == 0
    assert parse_constants("NDIM=4")["NDIM"] == 4
    with pytest.raises(FileNotFoundError):
        parse_constants(str(tmp_path / "c.missing"))
    f = tmp_path / "c.x"
    f.write_text("NDIM=5\n")
    assert parse_constants(str(f))["NDIM"] == 5 and parse_constants(f).path == str(f)


def test_error_names_file(tmp_path):
    f = tmp_path / "c.bad"
    f.write_text("NDIM=2\nNCOL=8\n")
    with pytest.raises(ConstantsError) as info:
        parse_constants(f)
    assert info.value.path == str(f) and info.value.line == 2
    assert str(f) in str(info.value) and "NCOL" in str(info.value)


def test_old_style_bad_value_line(examples_dir):
    text = (examples_dir / "ab/c.ab.1old").read_text().replace("15 4 3 1", "15 x 3 1")
    with pytest.raises(ConstantsError) as info:
        parse_constants(text)
    assert info.value.key == "NCOL" and info.value.line == 3


def test_mapping_api():
    c = Constants({"NDIM": 3, "ICP": [1]})
    assert c.get("NTST") == 20 and c["ITMX"] == 9 and c["RL0"] == -HUGE
    assert c["RL0"] == -0.99995 * sys.float_info.max
    assert "NTST" not in c and "NDIM" in c and len(c) == 2
    c["NTST"] = 50
    assert c.user_keys == ["NDIM", "ICP", "NTST"]
    with pytest.raises(ConstantsError, match="NCOL"):
        c["NCOL"] = 12
    assert "NCOL" not in c
    with pytest.raises(ConstantsError, match="Unknown AUTO constant XYZ"):
        c["XYZ"] = 1
    with pytest.raises(ConstantsError, match="Unknown AUTO constant XYZ"):
        c.get("XYZ")
    d = c.copy(NTST=10, DS=-0.02)
    assert d["NTST"] == 10 and c["NTST"] == 50 and d["DS"] == -0.02
    lst = c["ICP"]
    lst.append(99)                       # values are copies
    assert c["ICP"] == [1]
    del c["NTST"]
    assert c["NTST"] == 20
    assert set(KEYS) == set(DEFAULTS)


def test_names_checked_when_set():
    c = Constants({"parnames": {1: "a"}, "ICP": ["a"]})
    with pytest.raises(ConstantsError, match="Unknown parameter name 'b'"):
        c["ICP"] = ["b"]
    assert c["ICP"] == ["a"]
    with pytest.raises(ConstantsError, match="Unknown parameter name 'a'"):
        c["parnames"] = {1: "z"}               # ICP would lose its name
    assert c["parnames"] == {1: "a"}


def _header_ints(b_file):
    """'KEY=  value' integers from the main block of an AUTO b. header."""
    out = {}
    for line in b_file.read_text().splitlines():
        if "User-specified" in line:
            break
        for key, val in re.findall(r"([A-Z]+)\s*=\s*(-?\d+)(?![.\d])", line):
            out[key] = int(val)
    return out


@pytest.mark.parametrize("cfile, bfile, itp", RUNS)
def test_effective_matches_auto_headers(examples_dir, cfile, bfile, itp):
    c = parse_constants(examples_dir / cfile)
    e = effective(c, restart_itp=itp)
    for key, value in _header_ints(examples_dir / bfile).items():
        assert e[key] == value, key


def test_effective_rules(examples_dir):
    ab1 = effective(parse_constants(examples_dir / "ab/c.ab.1"))
    assert ab1["NPAR"] == 11 and ab1["THL"] == {}
    ab2 = effective(parse_constants(examples_dir / "ab/c.ab.2"))
    assert ab2["NPAR"] == 12 and (ab2["NBC"], ab2["NINT"]) == (2, 1)
    assert ab2["THL"] == {11: 0.0} and ab2["ICP"] == [1, 11]
    assert ab2["DS"] == pytest.approx(0.01 * (1 + 1e-7), rel=1e-15)
    assert ab2["DSMAX"] == pytest.approx(0.5 * (1 + 1e-7), rel=1e-15)
    assert ab2["DSMIN"] == pytest.approx(0.005 / (1 + 1e-7), rel=1e-15)
    pf = effective(parse_constants(examples_dir / "pf/c.pf"))
    assert pf["NPAR"] == 11
    assert effective(parse_constants(examples_dir / "ab8/c.ab8.1"))["NPAR"] == 36
    ab3 = effective(parse_constants(examples_dir / "ab/c.ab.3"), restart_itp=2)
    assert ab3["NDIM"] == 5 and ab3["ITPST"] == 2 and ab3["UZSTOP"] == [(3, 0.5), (3, 4.0)]
    assert effective(parse_constants(examples_dir / "ab/c.ab.4"), restart_itp=3)["NDIM"] == 6


def test_effective_defaults_and_adjustments():
    e = effective(Constants({"IPS": 2, "ICP": [1], "DS": 0.0, "DSMIN": 0.0, "ISP": 1}))
    assert e["ICP"] == [1, 11] and e["THL"] == {11: 0.0} and e["NPAR"] == 36
    assert e["DS"] == pytest.approx(0.1 * (1 + 1e-7), rel=1e-15)
    assert e["DSMIN"] == pytest.approx(1e-5 / (1 + 1e-7), rel=1e-15)
    assert (e["RL0"], e["RL1"], e["A0"], e["A1"]) == (-HUGE, HUGE, -HUGE, HUGE)
    # an explicit THL={} stays empty (the old-style pitfall)
    assert effective(Constants({"IPS": 2, "THL": {}}))["THL"] == {}
    # NPAR: max ICP, 11 for IPS=1, 12 for torus detection, restart NPAR
    assert effective(Constants({"IPS": 0, "NPAR": 3}))["NPAR"] == 3
    assert effective(Constants({"IPS": 0, "NPAR": 3, "ICP": [1, 14]}))["NPAR"] == 14
    assert effective(Constants({"IPS": 2, "NPAR": 3, "ISP": 4}))["NPAR"] == 12
    assert effective(Constants({"IPS": 2, "NPAR": 3, "ISP": 1}))["NPAR"] == 11
    assert effective(Constants({"IPS": 1, "NPAR": 3}), restart_npar=20)["NPAR"] == 20
    assert effective(Constants({"NDIM": 4}), NDIM=9)["NDIM"] == 9
    e = effective(Constants({"ISW": 2, "NDIM": 3, "TY": "HB"}))
    assert e["NDIM"] == 8 and e["ITPST"] == 3


@pytest.mark.parametrize("spec, expected", [
    ("LP0", (2, 0)), ("HB3", (3, 3)), ("BP0", (1, 0)), ("UZ3", (-4, 3)), ("PD1", (7, 1)),
    ("TR2", (8, 2)), ("EP1", (9, 1)), ("LP", (2, -1))])
def test_parse_spec(spec, expected):
    assert parse_spec(spec) == expected


def test_type_codes():
    # codes as they appear in AUTO's golden b./s. files (ab runs 1-4, lor, pf)
    assert [ty_name(i) for i in (9, 2, 3, 1, 4, -4, 5, -9, 0)] == \
        ["EP", "LP", "HB", "BP", "RG", "UZ", "LP", "MX", ""]
    assert [ty_name(i) for i in (-21, 22, -24, 29, -32, -34, 39, -29)] == \
        ["BT", "LP", "UZ", "EP", "GH", "UZ", "EP", "MX"]
    assert ty_code("HB") == 3 and ty_code("lp") == 2 and ty_code("LP", periodic=True) == 5
    assert ty_code("GH") == -32 and ty_code("UZ") == -4
    with pytest.raises(ConstantsError):
        ty_code("QQ")


def test_parse_number():
    assert parse_number("1.0D+00") == 1.0
    assert parse_number("-1.7976+308") == -1.7976e308
    assert parse_number("1.0-100") == 1.0e-100
    assert parse_number("2.5E-001") == 0.25
    with pytest.raises(ValueError):
        parse_number("abc")


def test_auto_parseC_reads_our_constants(examples_dir, tmp_path, monkeypatch):
    """AUTO's own parseC reads what Constants.write produces."""
    auto_dir = "/usr/lib/auto-07p/python"
    if not __import__("os").path.isdir(auto_dir + "/auto"):
        pytest.skip("AUTO-07p's Python package is not installed")
    monkeypatch.syspath_prepend(auto_dir)
    from auto import parseC
    for name in ("lor/c.lor.2", "ab/c.ab.3", "ab/c.ab.1old"):
        c = parse_constants(examples_dir / name)
        out = tmp_path / ("c." + name.replace("/", "_"))
        c.write(out)
        theirs = parseC.parseC(str(out))
        for key in c.user_keys:
            value = theirs[key]
            if isinstance(c[key], dict):          # parseC keeps dicts as [[k, v], ...]
                value = {k: v for k, v in value}
            assert value == c[key], (name, key)
