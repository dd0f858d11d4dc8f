"""Tests of flexlab.params: defaults and validation of every field."""

import math
from dataclasses import fields, replace

import numpy as np
import pytest

from flexlab import J_INCREASED, J_NOMINAL, ShaftParams
from flexlab.params import check_number

DESIGN_TABLE = {"J": 402e-6, "R": 4.0, "Kt": 0.04, "Ku": 0.04, "Kv": 2.0e-5, "f": 0.01, "T1": 0.02}


def test_defaults_are_the_design_table():
    p = ShaftParams()
    assert {f.name: getattr(p, f.name) for f in fields(p)} == DESIGN_TABLE
    assert J_NOMINAL == 402e-6
    assert J_INCREASED == 2 * J_NOMINAL


def test_frozen():
    with pytest.raises(AttributeError):
        ShaftParams().J = 1.0


def test_numpy_scalars_are_stored_as_float():
    p = ShaftParams(J=np.float32(5e-4), R=np.int64(3))
    assert type(p.J) is float and type(p.R) is float
    assert p.R == 3.0


@pytest.mark.parametrize("name", list(DESIGN_TABLE))
@pytest.mark.parametrize("bad", [-1, float("nan"), float("inf"), -float("inf")])
def test_out_of_range_values_name_the_field(name, bad):
    with pytest.raises(ValueError, match=rf"ShaftParams\.{name} must be a finite real number >=? 0"):
        ShaftParams(**{name: bad})


@pytest.mark.parametrize("name", [n for n in DESIGN_TABLE if n != "Kv"])
def test_zero_is_refused_where_it_is_unphysical(name):
    with pytest.raises(ValueError, match=rf"ShaftParams\.{name} must be a finite real number > 0"):
        ShaftParams(**{name: 0})


def test_zero_friction_is_allowed():
    assert ShaftParams(Kv=0).Kv == 0.0


@pytest.mark.parametrize("name", list(DESIGN_TABLE))
@pytest.mark.parametrize("bad", ["big", None, 1j, True, [1.0]])
def test_non_numbers_name_the_field_and_type(name, bad):
    with pytest.raises(TypeError, match=rf"ShaftParams\.{name} must be a finite real number .* got .* of type"):
        ShaftParams(**{name: bad})


def test_the_issue_examples_for_J():
    for bad, error in [(0, ValueError), (-1, ValueError), (float("nan"), ValueError),
                       (float("inf"), ValueError), ("big", TypeError)]:
        with pytest.raises(error) as info:
            ShaftParams(J=bad)
        message = str(info.value)
        assert "ShaftParams.J" in message and "> 0" in message and "kg m²" in message


def test_replace_validates_too():
    with pytest.raises(ValueError, match="ShaftParams.f"):
        replace(ShaftParams(), f=-0.01)


def test_check_number_inclusive_bound():
    assert check_number("x", 0, inclusive=True) == 0.0
    assert math.isclose(check_number("x", 2.5, minimum=1.0), 2.5)
    with pytest.raises(ValueError, match=r"x must be a finite real number > 1 \(in V\), got 1.0"):
        check_number("x", 1, minimum=1.0, unit="V")


# ---------------------------------------------------------------------------- the rig's variants (issue 31.6)

def test_a_variant_moves_every_mechanical_constant_within_its_spread_and_nothing_else():
    from flexlab import LabParams
    from flexlab.params import VARIANT_SPREAD, VARIED

    shipped = LabParams()
    least, most = VARIANT_SPREAD
    seen = set()
    for seed in range(40):
        rig = shipped.variant(seed)
        assert rig == shipped.variant(seed) and rig.Ms >= rig.Mc
        for field in fields(LabParams):
            if field.name in VARIED and field.name != "Ms":
                share = getattr(rig, field.name) / getattr(shipped, field.name) - 1
                assert least - 1e-12 <= abs(share) <= most + 1e-12, (seed, field.name, share)
                seen.add((field.name, share > 0))
            elif field.name != "Ms":  # the motor's data sheet, the control unit, the limits
                assert getattr(rig, field.name) == getattr(shipped, field.name), (seed, field.name)
    assert len(seen) == 2 * (len(VARIED) - 1)  # every constant both up and down
    assert len({shipped.variant(seed).J1 for seed in range(40)}) == 40
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got -1"):
        shipped.variant(-1)


def test_the_environment_names_the_rig_a_notebook_measures(monkeypatch):
    from flexlab import LabParams, VirtualLab
    from flexlab.params import RIG_VARIANT_ENV, default_rig

    assert VirtualLab().lab == LabParams() and "variant" not in VirtualLab().metadata()
    monkeypatch.setenv(RIG_VARIANT_ENV, "17")
    rig = VirtualLab(seed=3)
    assert rig.lab == LabParams().variant(17) == default_rig() and rig.metadata()["variant"] == 17
    assert VirtualLab(LabParams()).variant is None  # constants given are those constants
    monkeypatch.setenv(RIG_VARIANT_ENV, "many")
    with pytest.raises(ValueError, match="FLEXLAB_RIG_VARIANT must be a whole number >= 0"):
        VirtualLab()


def test_a_design_right_on_the_shipped_rig_stays_right_on_its_variants():
    """The fastest design the specification allows (settling 3.0 s of 3.5 s on the shipped rig) meets task 10's
    criteria on the rig's variants too: the spread is small enough that right work keeps its verdict."""
    from flexlab import LabParams, VirtualLab, run_closed_loop
    from flexlab.pi import check_on_rig, fastest_design
    from flexlab.profiles import closed_loop_disturbance, reference_steps

    design = fastest_design()
    missed = []
    for seed in range(30):
        rig = LabParams().variant(seed)
        for profile, signals in (("reference_steps", reference_steps), ("closed_loop_disturbance",
                                                                        closed_loop_disturbance)):
            run = run_closed_loop(VirtualLab(rig), design.discrete(), *signals())
            missed += [(seed, c.name, c.reason) for c in check_on_rig(run, profile) if not c.passed]
    assert not missed, missed
