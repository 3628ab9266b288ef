"""Per-UAV schedules (``curve.per_uav=[T,theta]``): each UAV's start offset T_i (s) and rotation
theta_i (rad) as design parameters, searched through ``curve.search`` (issue 14, item 3)."""

import json
import math

import pytest
import torch

from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import build_physics
from uavrl.physics import CoverageSpec, EnergySpec, evaluate_designs

F64 = torch.float64
CASES = [
    ("spiral", []),
    ("spiral", ["curve.wrap=period2", "scenario.N=3"]),
    ("oval", []),
    ("oval", ["curve.schedule=both"]),
    ("oval", ["curve.schedule=rotate", "scenario.N=4"]),
]


def physics(*overrides: str, config: str = "evaluate"):
    return build_physics(compose(config, list(overrides)))


def assert_identical(base, per) -> None:
    """Positions over 4100 s, power and maps of the two configs' designs are equal bit for bit."""
    t = torch.arange(0.0, 4100.0, 0.7, dtype=F64)
    assert torch.equal(base.curve.positions(base.design, t), per.curve.positions(per.design, t))
    spec = CoverageSpec(grid_n=21, dt=2.0)
    a, b = (evaluate_designs(p.curve, p.design, EnergySpec(), spec) for p in (base, per))
    assert torch.equal(a.avg_power_w, b.avg_power_w)
    assert torch.equal(a.cov.pc, b.cov.pc) and torch.equal(a.cov.tmax, b.cov.tmax)


@pytest.mark.parametrize("family,opts", CASES)
@pytest.mark.parametrize("groups", ["[T,theta]", "[T]", "[theta]"])
def test_the_default_schedule_reproduces_the_family_bit_for_bit(family, opts, groups):
    """At their defaults the per-UAV columns hold the family's own T_i and theta_i (computed by the
    same arithmetic), so positions, power and maps are identical, not merely close."""
    base = physics(f"curve={family}", *opts)
    per = physics(f"curve={family}", *opts, f"curve.per_uav={groups}")
    n = base.scenario.N
    assert per.curve.dim == base.curve.dim + n * groups.count(",") + n
    assert per.curve.param_names[:2] == base.curve.param_names[:2] and per.curve.param_names[-1] == "tau"
    assert_identical(base, per)
    assert per.space.names == base.space.names  # the default search stays the family's two


def test_an_offset_moves_one_uav_in_time_and_a_phase_turns_it():
    """T3 + 70 s: UAV 3 is where it was 70 s earlier, the others unchanged bit for bit; theta2 + 0.4:
    UAV 2's positions turned by 0.4 rad about the centre (to the rounding of cos/sin of angles up
    to ~80 rad: ~1e-14 rad x rho = 4e-11 m; 1e-8 m allowed)."""
    p = physics("curve=spiral", "curve.per_uav=[T,theta]")
    names = p.curve.param_names
    t = torch.arange(100.0, 1100.0, 0.5, dtype=F64)
    moved = p.design.clone()
    moved[0, names.index("T3")] += 70.0
    moved[0, names.index("theta2")] += 0.4
    before, after = p.curve.positions(p.design, t)[0], p.curve.positions(moved, t)[0]
    assert torch.equal(after[[0, 3, 4]], before[[0, 3, 4]])
    earlier = p.curve.positions(p.design, t - 70.0)[0, 2]
    assert float((after[2] - earlier).abs().max()) < 1e-8
    c, s = math.cos(0.4), math.sin(0.4)
    turned = torch.stack((c * before[1, :, 0] - s * before[1, :, 1], s * before[1, :, 0] + c * before[1, :, 1]), -1)
    assert float((after[1] - turned).abs().max()) < 1e-8
    ev = evaluate_designs(p.curve, torch.cat((p.design, moved)), EnergySpec(), CoverageSpec(grid_n=21, dt=2.0))
    assert ev.avg_power_w[0] == ev.avg_power_w[1]  # a UAV's schedule does not change its path's power
    assert not torch.equal(ev.cov.tmax[0], ev.cov.tmax[1])


def test_values_boxes_and_search_groups_from_the_config():
    p = physics(
        "curve=oval",
        "scenario.N=3",
        "curve.per_uav=[T]",
        "curve.T=[10,20,30.5]",
        "curve.box.T=[0,500]",
        "curve.search=[a,T]",
        config="optimize",
    )
    names = p.curve.param_names
    assert names == ("a", "b", "T1", "T2", "T3", "tau")
    assert p.design[0, 2:5].tolist() == [10.0, 20.0, 30.5]
    assert p.box[:, 2:5].tolist() == [[0.0] * 3, [500.0] * 3]
    assert p.space.names == ("a", "T1", "T2", "T3")  # the group T stands for its N parameters
    q = physics("curve=spiral", "curve.per_uav=[theta]", "curve.search=[theta3,k]", config="optimize")
    assert q.space.names == ("k", "theta3") and q.box[:, q.curve.param_names.index("theta1")].tolist() == [
        0.0,
        2 * math.pi,
    ]
    period = physics("curve=spiral", "curve.per_uav=[T]").box[:, 2]
    assert period.tolist() == [0.0, 4000.0]  # one period of the default design (4 tau, wrap period4)
    assert physics("curve=spiral", "curve.per_uav=[T]").curve.describe()["per_uav"] == "T"


@pytest.mark.parametrize(
    "overrides,words",
    [
        (["curve.per_uav=[T,phase]"], "curve.per_uav=[T,phase]: unknown group 'phase'; allowed a list of T, theta"),
        (["curve.per_uav=[T,T]"], "curve.per_uav=[T,T]: 'T' is listed twice"),
        (
            ["curve.per_uav=[T]", "curve.T=[1,2,3]"],
            "curve.T has 3 values for scenario.N=5 UAVs: allowed a list of 5 (or [] for the defaults)",
        ),
        (["curve.theta=[0,1,2,3,4]"], "curve.theta=[0.0, 1.0, 2.0, 3.0, 4.0] needs curve.per_uav to list 'theta'"),
        (["curve.per_uav=[T]", "curve.T=[0,1,2,3,nan]"], "curve.T[4]=nan must be a finite number"),
        (["curve.per_uav=[T]", "curve.box.T=[5,1]"], "curve.box.T=[5.0, 1.0]: allowed [low, high] with low < high"),
        (["curve.search=[T]"], "curve.search=[T]: unknown parameter 'T' of curve=spiral"),
    ],
)
def test_bad_per_uav_settings_are_refused_in_one_line(overrides, words):
    with pytest.raises(ConfigError) as info:
        physics("curve=spiral", *overrides, config="optimize")
    assert words in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_a_search_over_the_schedule_moves_only_the_schedule(tmp_path, monkeypatch):
    """``optimize curve.per_uav=[T,theta] curve.search=[T]``: every evaluated design keeps k, zeta,
    theta_i and tau at their values, the offsets move, and the result names the ten parameters."""
    from test_design_space import _optimize

    overrides = [
        "optimizer=random",
        "problem=P3a",
        "curve=spiral",
        "curve.per_uav=[T,theta]",
        "curve.search=[T]",
        "budget=10",
        "validate=2",
    ]
    result, designs = _optimize(tmp_path, monkeypatch, overrides)
    p = physics("curve=spiral", "curve.per_uav=[T,theta]")
    names = list(p.curve.param_names)
    fixed = [j for j, n in enumerate(names) if not n.startswith("T")]
    assert designs.shape == (10, 13)
    assert torch.equal(designs[:, fixed], p.design[:, fixed].expand(10, -1))
    assert all(len(torch.unique(designs[:, names.index(f"T{i}")])) > 5 for i in range(1, 6))
    assert result["searched"] == [f"T{i}" for i in range(1, 6)] and list(result["design"]) == names
    assert result["best"]["conventions"]["per_uav"] == "T,theta"
    json.dumps(result, allow_nan=False)


def test_a_designs_file_may_leave_the_schedule_out(tmp_path):
    """A CSV of the family's own columns gets the run's T_i and theta_i (and tau)."""
    from uavrl.configuration.designs import load_designs

    p = physics("curve=oval", "scenario.N=2", "curve.per_uav=[T,theta]", "curve.theta=[0.5,1.5]")
    f = tmp_path / "d.csv"
    f.write_text("b,a\n3000,1000\n")
    got = load_designs(f, p.curve, default=p.design)
    assert got.tolist() == [[1000.0, 3000.0, *p.design[0, 2:4].tolist(), 0.5, 1.5, 1000.0]]
    f.write_text("a,b,T1,T2\n1000,3000,5,6\n")
    assert load_designs(f, p.curve, default=p.design)[0, 2:4].tolist() == [5.0, 6.0]
    f.write_text("a,T1\n1000,5\n")
    with pytest.raises(ConfigError, match="without tau, or a whole per-UAV group.*; column b is missing$"):
        load_designs(f, p.curve, default=p.design)


def test_a_designs_file_with_part_of_a_per_uav_group_is_refused_naming_the_missing_column(tmp_path):
    """Guards the optional schedule columns taken one by one: T1 without T2 gave UAV 2 the run's
    T2 silently."""
    from uavrl.configuration.designs import load_designs

    p = physics("curve=oval", "scenario.N=2", "curve.per_uav=[T,theta]")
    f = tmp_path / "d.csv"
    f.write_text("a,b,T1,theta1,theta2\n1000,3000,5,0,1\n")
    with pytest.raises(
        ConfigError,
        match=r"; column T2 of group T is missing \(T1 given\): give all 2 columns of a "
        r"per-UAV group or none$",
    ):
        load_designs(f, p.curve, default=p.design)


# ---- each UAV its own family parameters (curve.per_uav=[k,zeta] / [a,b]) ------------------------------
@pytest.mark.parametrize(
    "family,groups,opts",
    [
        ("spiral", "[k,zeta]", []),
        ("oval", "[a,b]", []),
        ("spiral", "[zeta,T,theta]", ["curve.wrap=period2"]),
        ("oval", "[a,b,T,theta]", ["curve.schedule=both", "scenario.N=4"]),
    ],
)
def test_own_family_parameters_at_their_defaults_are_the_family_bit_for_bit(family, groups, opts):
    """Every UAV starts at curve.<name>, so positions, power and maps are identical; D = 4N + 1 with
    the schedules too (21 for N = 5, 17 for N = 4)."""
    base = physics(f"curve={family}", *opts)
    per = physics(f"curve={family}", *opts, f"curve.per_uav={groups}")
    n = base.scenario.N
    assert per.curve.dim == base.curve.dim + (n - 1) * sum(g in groups for g in base.curve.own_names) + n * (
        "T" in groups
    ) + n * ("theta" in groups)
    assert_identical(base, per)


def test_a_uavs_own_parameters_move_only_it_and_the_power_is_the_fleets_mean():
    """k3 = 0.5, zeta3 = 30: UAV 3 flies the family's (k = 0.5, zeta = 30) path at its own schedule,
    the others the default; the power is the mean of the five UAVs' family powers. Positions agree
    to rounding, not bit for bit: the per-UAV rows broadcast differently, and torch may take its
    vectorised or its scalar sin, cos and pow for a sample (a few ulp apart: 1.4e-12 m seen on an
    AVX-512 CPU, an ulp at 4 km being 4.5e-13 m); 1e-9 m is far below any design's effect (metres)."""
    base = physics("curve=spiral")
    per = physics("curve=spiral", "curve.per_uav=[k,zeta]")
    names = per.curve.param_names
    d = per.design.clone()
    d[0, names.index("k3")], d[0, names.index("zeta3")] = 0.5, 30.0
    other = base.design.clone()
    other[0, 0], other[0, 1] = 0.5, 30.0
    t = torch.arange(0.0, 4000.0, 0.9, dtype=F64)
    got = per.curve.positions(d, t)[0]
    close = dict(rtol=0.0, atol=1e-9)  # m: rounding of the transcendental functions (docstring)
    torch.testing.assert_close(got[[0, 1, 3, 4]], base.curve.positions(base.design, t)[0, [0, 1, 3, 4]], **close)
    torch.testing.assert_close(got[2], base.curve.positions(other, t)[0, 2], **close)
    assert (got[2] - base.curve.positions(base.design, t)[0, 2]).abs().max() > 100.0  # UAV 3 moved
    p_base, p_other = (float(base.curve.average_power(x)) for x in (base.design, other))
    assert float(per.curve.average_power(d)) == pytest.approx((4 * p_base + p_other) / 5, rel=1e-12)
    assert abs(p_other - p_base) > 10.0  # a real difference: the mean is no accident


def test_each_uavs_own_oval_keeps_a_below_b():
    p = physics("curve=oval", "curve.per_uav=[a,b]", "curve.search=[a]", config="optimize")
    assert p.space.names == ("a1", "a2", "a3", "a4", "a5")  # the group a stands for its N parameters
    names = p.curve.param_names
    d = p.design.clone()
    d[0, names.index("a2")] = 3900.0
    d[0, names.index("b2")] = 3000.0
    assert not bool(p.curve.feasible(d)[0])
    with pytest.raises(ConfigError, match=r"UAV 2: curve.a=3900 > curve.b=3000"):
        p.curve.check_params(d)
    moved = p.space.project(d)  # a searched, b not: a2 lowered to b2, nothing else moves
    assert float(moved[0, names.index("a2")]) == 3000.0 and bool(p.curve.feasible(moved)[0])
    keep = [j for j, n in enumerate(names) if n != "a2"]
    assert torch.equal(moved[0, keep], d[0, keep])
    with pytest.raises(ConfigError, match=r"unknown group 'k'; allowed a list of T, theta .* and a, b"):
        physics("curve=oval", "curve.per_uav=[k]")
