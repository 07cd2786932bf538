"""The RON reader, on its own and on every scene file in the repository."""

from __future__ import annotations

import math

import pytest

from sphlog import RonError
from sphlog.ron import loads
from conftest import REPO


def test_structs_variants_and_values() -> None:
    text = """#![enable(unwrap_variant_newtypes)]
    (
        case: heat_plate(n_p: 8, kernel: cubic, boundary: virtual_type_i(spacing_dx: 0.5, lennard_jones: None)),
        stiffness: tait_b(85000.0),
        free_surface: Some(threshold: 1.5, pressure: keep),
        domain: Some((-0.1, 0.0), (2.0, 0.3)),
        gravity: (0.0, -9.81),
        times: [0.4, 0.8,],
        opt: Some(3),
        unit: (),
        bare: empty(),
        dt: 1e-5,
        big: 2E+3,
        n: -12,
        hex: 0x1F,
        under: 1_000,
        yes: true,
        no: false,
        s: "a \\"quoted\\" \\u{e9}\\n",
        raw: r#"say "hi""#,
        c: 'x',
        m: {"a": 1, (1, 2): [3]},
        w: wall(name: "left", closed: true),
    )"""
    v = loads(text)
    assert v["case"] == {
        "name": "heat_plate",
        "n_p": 8,
        "kernel": "cubic",
        "boundary": {"name": "virtual_type_i", "spacing_dx": 0.5, "lennard_jones": None},
    }
    assert v["stiffness"] == {"name": "tait_b", "values": [85000.0]}
    assert v["free_surface"] == {"threshold": 1.5, "pressure": "keep"}
    assert v["domain"] == [[-0.1, 0.0], [2.0, 0.3]]
    assert v["gravity"] == [0.0, -9.81]
    assert v["times"] == [0.4, 0.8]
    assert v["opt"] == 3 and v["unit"] is None and v["bare"] == {"name": "empty"}
    assert v["dt"] == 1e-5 and isinstance(v["dt"], float) and v["big"] == 2000.0
    assert v["n"] == -12 and v["hex"] == 31 and v["under"] == 1000
    assert isinstance(v["n"], int)
    assert v["yes"] is True and v["no"] is False
    assert v["s"] == 'a "quoted" \u00e9\n' and v["raw"] == 'say "hi"' and v["c"] == "x"
    assert v["m"] == {"a": 1, (1, 2): [3]}
    # A struct with a field called `name`: the variant's name goes under "variant".
    assert v["w"] == {"variant": "wall", "name": "left", "closed": True}


def test_comments_and_special_floats() -> None:
    v = loads("/* a /* nested */ comment */ (a: inf, // line\n b: -inf, c: NaN, d: [])")
    assert v["a"] == math.inf and v["b"] == -math.inf and math.isnan(v["c"]) and v["d"] == []


@pytest.mark.parametrize(
    "text, where",
    [("(a: 1", "line 1"), ("(a: 1,\n b: )", "line 2"), ("(a: 1) x", "after the value"), ('"open', "not closed")],
)
def test_errors_say_where(text: str, where: str) -> None:
    with pytest.raises(RonError, match=where):
        loads(text)


SCENES = sorted((REPO / "cases").glob("**/*.ron"))


@pytest.mark.skipif(not SCENES, reason="no scene files beside this package")
@pytest.mark.parametrize("path", SCENES, ids=[p.name for p in SCENES])
def test_every_scene_file_parses(path) -> None:
    scene = loads(path.read_text())
    for key in ("dt", "t_end", "frame_every", "stats_every"):
        assert isinstance(scene[key], (int, float)), key
    assert isinstance(scene["case"]["name"], str)
