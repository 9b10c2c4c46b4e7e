"""bom_rows on hand-made parts and spring rows: every row of the bill of materials written out by hand
(issue 34: the mutation score's survivors). The parts are 15 mm deep (docs/model.md); a pin is the
finger's depth plus each spring's body and 1 mm beside it."""

from __future__ import annotations

from types import SimpleNamespace

import gripperopt as g

bom_rows, Spring, SpringRow = g.fab_bom.bom_rows, g.springs.Spring, g.springs.SpringRow

PARTS = SimpleNamespace(
    settings=SimpleNamespace(bore_radius=1.6, pin_diameter_mm=3.0, tendon_diameter_mm=0.8),
    dims=SimpleNamespace(L0=21.5, u0=(1.0, 2.0, 3.0), u1=(41.0, 32.5, 23.0), W=9.0, R=(4.0, 3.5, 3.0)),
)


def _spring(body_mm: float, rate: float) -> Spring:
    return Spring(
        wire_mm=0.5,
        coil_mm=5.0,
        coils=6.5,
        leg_mm=12.0,
        rate=rate,
        rate_error=0.0,
        stress_mpa=900.0,
        limit_mpa=1500.0,
        outer_mm=5.5,
        body_mm=body_mm,
    )


def _row(joint, sset, S, spring, note=""):
    return SpringRow(joint, sset, "box", S, 30.0, 0.01, 4.0, spring, (), note)


ROWS = [
    _row(1, "S", 0.05, _spring(4.0, 0.0501)),  # one spring on pin 1
    _row(2, "SE", 0.02, _spring(3.0, 0.02), note="2.0 % soft"),  # two on pin 2
    _row(2, "SP", 0.03, _spring(2.5, 0.03)),
    _row(3, "SE", 0.0, None),  # no stiffness: no spring
    _row(3, "SP", 0.01, None, note="no music wire fits"),
    _row(3, "lock box", 0.5, None, note="a lock"),
]


def test_every_row_of_the_bill_of_materials():
    lengths = {"rest": 100.04, "box": 98.46, "cylinder": 97.25}
    got = bom_rows(PARTS, ROWS, lengths, {"palm": "palm.step", "phalanx1": "p1.step"})
    pin = "steel dowel pin (bore 3.2 mm; R{j} = {R} mm is the tendon's wrap radius around it)"
    sheet = "springs.csv"
    expected = [
        ("palm", 1, "printed part (both joint 1s, stops, tendon exits)", "43.0 x 15.0 x 10.0 mm", "palm.step"),
        ("phalanx1", 2, None, "body 40.0 x 9.0 x 15.0 mm", "p1.step"),
        ("phalanx2", 2, None, "body 30.5 x 9.0 x 15.0 mm", ""),
        ("phalanx3", 2, None, "body 20.0 x 9.0 x 15.0 mm", ""),
        (
            "pin joint 1",
            2,
            pin.format(j=1, R="4.0") + "; longer by the spring's body, which sits on it beside the part",
            "d 3.0 x 20.0 mm",  # 15 + (4 + 1)
            "",
        ),
        (
            "pin joint 2",
            2,
            pin.format(j=2, R="3.5") + "; longer by both springs' bodies, one on each side of the finger",
            "d 3.0 x 22.5 mm",  # 15 + (3 + 1) + (2.5 + 1)
            "",
        ),
        ("pin joint 3", 2, pin.format(j=3, R="3.0"), "d 3.0 x 15.0 mm", ""),
        (
            "spring joint 1 (S)",
            2,
            "music-wire torsion spring, k = 0.0501 N·m/rad for S = 0.05",
            "wire 0.50, mean coil 5.0, 6.5 coils, legs 12.0 mm",
            sheet,
        ),
        (
            "spring joint 2 (SE)",
            2,
            "music-wire torsion spring, k = 0.02 N·m/rad for S = 0.02 (2.0 % soft)",
            "wire 0.50, mean coil 5.0, 6.5 coils, legs 12.0 mm",
            sheet,
        ),
        (
            "spring joint 2 (SP)",
            2,
            "music-wire torsion spring, k = 0.03 N·m/rad for S = 0.03",
            "wire 0.50, mean coil 5.0, 6.5 coils, legs 12.0 mm",
            sheet,
        ),
        ("spring joint 3 (SE)", 0, "none", "", sheet),
        ("spring joint 3 (SP)", 2, "no music wire fits", "", sheet),
        ("spring joint 3 (lock box)", 2, "a lock", "", sheet),
        ("lock joint 3 (box)", 2, None, "", ""),
        (
            "tendon",
            2,
            "braided line; model length fingertip to palm exit: rest 100.0 mm, box 98.5 mm, cylinder 97.2 mm; "
            "add the run to the actuator and knots",
            "d 0.8 mm",
            "",
        ),
    ]
    assert [r["item"] for r in got] == [e[0] for e in expected], [r["item"] for r in got]
    for r, (item, qty, description, size, file) in zip(got, expected):
        assert (r["qty"], r["size"], r["file"]) == (qty, size, file), f"{item}: got {r}"
        if description is not None:
            assert r["description"] == description, f"{item}: got {r['description']!r}"
    assert "engaged with the finger open for the box grasps" in got[-2]["description"], got[-2]


def test_the_tendon_row_without_grasps_or_a_rest_length():
    rows = bom_rows(PARTS, [], {}, {})
    tendon = rows[-1]
    assert tendon["item"] == "tendon" and "rest nan mm; add the run" in tendon["description"], tendon
    only_rest = bom_rows(PARTS, [], {"rest": 80.0}, {})[-1]["description"]
    assert "rest 80.0 mm; add the run" in only_rest, only_rest
