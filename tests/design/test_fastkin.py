"""The fast path agrees with the full build (xacro, URDF, Pinocchio) to 1e-9 m."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modrobot.design.candidate import Candidate, Part
from modrobot.design.fastkin import GRAVITY, FastChain, reach_bound
from modrobot.design.records import Records
from modrobot.design.task import rpy_matrix
from modrobot.errors import DesignError, ParameterError
from modrobot.kinematics.model import Kinematics
from modrobot.modules.catalog import Catalog
from tests.design.chains import random_chain

TOL = 1e-9
FAMILIES = ("generic", "hebi")


def _full(cand: Candidate) -> Kinematics:
    """Pinocchio on the full build's URDF (xacro expansion of every module)."""
    return Kinematics(cand.assembly("fastkin_check").urdf)


def _chains(family: str, n: int, seed: int) -> list[Candidate]:
    rng = np.random.default_rng(seed)
    return [random_chain(rng, family, Catalog.default()) for _ in range(n)]


def _configs(chain: FastChain, rng: np.random.Generator, n: int = 3) -> np.ndarray:
    lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
    hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
    return rng.uniform(lo, hi, (n, chain.dof))


@pytest.mark.parametrize("family", FAMILIES)
def test_every_frame_matches_the_full_build(family: str) -> None:
    """Every link frame of random chains (random parameters, random q) is where the full
    build puts it, to 1e-9 m and 1e-9 in rotation; masses agree."""
    rng = np.random.default_rng(1)
    for cand in _chains(family, 10, seed=2 if family == "generic" else 3):
        fast = FastChain.of(cand)
        kin = _full(cand)
        assert fast.joint_names == kin.joint_names
        assert fast.mass == pytest.approx(kin.mass(), abs=1e-9)
        for q in _configs(fast, rng):
            poses = fast.frame_poses(q)
            assert set(poses) >= set(kin._urdf.links)
            for name in kin._urdf.links:
                assert np.abs(poses[name] - kin.fk(q, frame=name)).max() < TOL, name


@pytest.mark.parametrize("family", FAMILIES)
def test_pinocchio_model_jacobian_and_gravity_match_the_full_build(family: str) -> None:
    """The fast Pinocchio model's frames, the batched tool Jacobian and the generalized
    gravity agree with Pinocchio on the full build's URDF."""
    rng = np.random.default_rng(4)
    for cand in _chains(family, 6, seed=5 if family == "generic" else 6):
        fast = FastChain.of(cand)
        kin = _full(cand)
        model = fast.pin_model
        data = model.createData()
        qs = _configs(fast, rng)
        rot, pos = fast.forward(qs)
        _, tool = fast.tool(rot, pos)
        jac = fast.jacobian(rot, pos, tool)
        grav = fast.gravity(rot, pos, np.array([0.0, 0.0, -9.81]))
        for b, q in enumerate(qs):
            pin.framesForwardKinematics(model, data, fast.pin_q(q))
            for name in kin._urdf.links:
                placed = data.oMf[model.getFrameId(name)].homogeneous
                assert np.abs(placed - kin.fk(q, frame=name)).max() < TOL, name
            assert np.abs(jac[b] - kin.jacobian(q)).max() < TOL
            full = pin.computeGeneralizedGravity(kin.model, kin.data, kin.to_pinocchio(q))
            expected = np.zeros(fast.dof)
            for i, name in enumerate(kin.joint_names):
                expected[i] = full[kin.model.joints[kin.model.getJointId(name)].idx_v]
            assert np.abs(grav[b] - expected).max() < 1e-7 * max(1.0, np.abs(expected).max())


def test_tool_pose_in_the_world_applies_the_base_pose() -> None:
    """fk(q) is the base pose times the full build's end-effector pose."""
    base = np.eye(4)
    base[:3, :3] = rpy_matrix([0.3, -0.2, 1.1])
    base[:3, 3] = [0.5, -0.25, 0.75]
    cand = _chains("generic", 1, seed=7)[0]
    fast = FastChain.of(cand, base=base)
    kin = _full(cand)
    for q in _configs(fast, np.random.default_rng(8)):
        assert np.abs(fast.fk(q) - base @ kin.fk(q)).max() < TOL


FITTED = [
    ("link", {"length": (0.05, 1.5), "radius": (0.01, 0.08)}),
    ("elbow", {"angle": (-3.0, 3.0), "length2": (0.02, 0.6)}),
    ("fixed_base", {"height": (0.05, 1.0)}),
    ("hebi_x5_link", {"extension": (0.05, 1.0), "twist": (-3.2, 3.2)}),
    ("hebi_r8_link", {"extension": (0.1, 0.6)}),
    ("tool_flange", {"length": (0.01, 0.3)}),
]


@pytest.mark.parametrize(("module", "ranges"), FITTED, ids=[m for m, _ in FITTED])
def test_fitted_segments_equal_expansions(module: str, ranges: dict) -> None:
    """A segment fitted over continuous parameters equals the expansion at fresh values
    (inside the fitted box) to 1e-9; outside it, values are expanded."""
    catalog = Catalog.default()
    info = catalog.get(module)
    fitted = Records({module: ranges})
    exact = Records()
    rng = np.random.default_rng(9)
    for _ in range(4):
        values = info.defaults()
        values.update({k: float(rng.uniform(lo, hi)) for k, (lo, hi) in ranges.items()})
        a = fitted.get(info, values).vector()
        b = exact.exact(info, values).vector()
        assert a.shape == b.shape
        assert np.abs(a - b).max() < TOL
    fits = [f for f in fitted._fits.values() if f is not None]
    assert fits, "expected the fit to be accepted"
    before = fitted.expansions
    outside = info.defaults()
    name, (lo, hi) = next(iter(ranges.items()))
    outside[name] = hi + 0.01 if hi + 0.01 <= info.parameter(name).range[1] else lo - 0.01
    assert (
        np.abs(fitted.get(info, outside).vector() - exact.exact(info, outside).vector()).max() < TOL
    )
    assert fitted.expansions == before + 1  # expanded, not extrapolated


def test_a_macro_that_branches_inside_the_interval_is_expanded_not_fitted() -> None:
    """The generic rod becomes a 1 mm disc below 1 mm: a fit over an interval reaching 0
    fails its check, and every value is expanded instead (still exact)."""
    info = Catalog.default().get("elbow")
    fitted = Records({"elbow": {"length": (0.0, 0.5)}})
    for length in (0.0, 0.0004, 0.2):
        values = {**info.defaults(), "length": length}
        a = fitted.get(info, values).vector()
        b = Records().exact(info, values).vector()
        assert np.abs(a - b).max() < TOL
    assert list(fitted._fits.values()) == [None]


def test_fast_chains_from_fits_match_the_full_build() -> None:
    """A whole chain of fitted segments (continuous lengths and twists) matches the full
    build."""
    records = Records(
        {
            "hebi_x5_link": {"extension": (0.1, 0.8), "twist": (-3.2, 3.2)},
            "link": {"length": (0.1, 1)},
        }
    )
    rng = np.random.default_rng(10)
    for _ in range(3):
        hebi = Candidate.of(
            [
                "hebi_base",
                "hebi_x8_9",
                ("hebi_x5_link", {"extension": rng.uniform(0.1, 0.8), "twist": rng.uniform(-3, 3)}),
                "hebi_x5_4",
                ("hebi_x5_link", {"extension": rng.uniform(0.1, 0.8), "twist": rng.uniform(-3, 3)}),
                "hebi_x5_1",
                "hebi_end_effector",
            ]
        )
        generic = Candidate.of(
            [
                "fixed_base",
                ("revolute", {"axis": [0, 1, 0]}),
                ("link", {"length": rng.uniform(0.1, 1)}),
                ("revolute", {"axis": [1, 0, 0]}),
                "tool_flange",
            ]
        )
        for cand in (hebi, generic):
            fast = FastChain.of(cand, records=records)
            kin = _full(cand)
            for q in _configs(fast, rng, 2):
                assert np.abs(fast.fk(q) - kin.fk(q)).max() < TOL
    assert records.expansions < 200


@pytest.mark.parametrize("family", FAMILIES)
def test_reach_bounds_bound_the_tool(family: str) -> None:
    """No configuration puts the tool farther from the base origin than reach_bound (nor
    from the first joint than its own bound); reach_bound of the parts, a sum over the
    modules, is at least the chain's own (measured from each body's origin)."""
    rng = np.random.default_rng(11)
    for cand in _chains(family, 8, seed=12):
        fast = FastChain.of(cand)
        assert reach_bound(cand.parts) >= fast.reach_bound - 1e-12
        qs = _configs(fast, rng, 200)
        rot, pos = fast.forward(qs)
        _, tool = fast.tool(rot, pos)
        assert np.linalg.norm(tool, axis=1).max() <= fast.reach_bound + 1e-12
        far = np.linalg.norm(tool - fast.first_joint, axis=1).max()
        assert far <= fast.reach_after_first + 1e-12


def test_bad_candidates_are_one_line_errors() -> None:
    """Modules that do not mount on each other, and unknown parameters, are errors that
    name the part."""
    with pytest.raises(DesignError, match="hebi_x8_9"):
        FastChain.of(Candidate.of(["fixed_base", "hebi_x8_9", "tool_flange"]))
    with pytest.raises(ParameterError, match=r"parts\[1\]\.lenght.*did you mean 'length'"):
        FastChain.of(
            Candidate((Part("fixed_base"), Part.of("link", {"lenght": 1}), Part("tool_flange")))
        )


@pytest.mark.parametrize("family", FAMILIES)
def test_collision_shapes_are_where_the_full_build_puts_them(family: str) -> None:
    """Every collision shape of the fast model has the full build's geometry and pose
    (URDF <collision> of each link, in document order)."""
    from lxml import etree

    rng = np.random.default_rng(13)
    for cand in _chains(family, 4, seed=14):
        fast = FastChain.of(cand)
        asm = cand.assembly("fastkin_check")
        kin = Kinematics(asm.urdf)
        root = etree.fromstring(asm.urdf.text.encode())
        expected: list[tuple[str, str, tuple[float, ...], np.ndarray]] = []
        for link in root.iter("link"):
            for col in link.findall("collision"):
                geom = col.find("geometry")[0]
                if geom.tag == "box":
                    dims = tuple(float(v) for v in geom.get("size").split())
                elif geom.tag == "cylinder":
                    dims = (float(geom.get("radius")), float(geom.get("length")))
                elif geom.tag == "sphere":
                    dims = (float(geom.get("radius")),)
                else:
                    continue
                origin = col.find("origin")
                pose = np.eye(4)
                if origin is not None:
                    pose[:3, 3] = [float(v) for v in origin.get("xyz", "0 0 0").split()]
                    pose[:3, :3] = rpy_matrix(
                        [float(v) for v in origin.get("rpy", "0 0 0").split()]
                    )
                expected.append((link.get("name"), geom.tag, dims, pose))
        shapes = fast.shapes
        assert sorted((s.link, s.kind) for s in shapes) == sorted((e[0], e[1]) for e in expected)
        q = _configs(fast, rng, 1)[0]
        rot, pos = fast.forward(q[None])
        for name, kind, dims, pose in expected:
            mine = [s for s in shapes if s.link == name and s.kind == kind]
            world = kin.fk(q, frame=name) @ pose
            placed = []
            for s in mine:
                p = np.eye(4)
                p[:3, :3] = rot[0, s.body] @ s.placement[:3, :3]
                p[:3, 3] = pos[0, s.body] + rot[0, s.body] @ s.placement[:3, 3]
                placed.append((np.abs(p - world).max(), s.dims))
            err, got = min(placed, key=lambda t: t[0])
            assert err < TOL and np.allclose(got, dims, atol=1e-12)


@settings(max_examples=8)
@given(seed=st.integers(0, 2**32 - 1), family=st.sampled_from(FAMILIES))
def test_any_chain_matches_the_full_build(seed: int, family: str) -> None:
    """Property: for any valid chain of a family and any configuration, the tool frame and
    the mass agree with the full build."""
    rng = np.random.default_rng(seed)
    cand = random_chain(rng, family, Catalog.default())
    fast = FastChain.of(cand)
    kin = _full(cand)
    assert fast.mass == pytest.approx(kin.mass(), abs=1e-9)
    for q in _configs(fast, rng, 2):
        assert np.abs(fast.fk(q) - kin.fk(q)).max() < TOL


def _variants(family: str, seed: int) -> list[Candidate]:
    """Random chains and, for each, variants in one part's length (one module sequence)."""
    rng = np.random.default_rng(seed)
    out = []
    for cand in _chains(family, 6, seed=seed + 1):
        out.append(cand)
        for k in range(1, len(cand.parts)):
            part = cand.parts[k]
            params = dict(part.params)
            if "length" in params:
                params["length"] = max(0.05, float(params["length"]) * rng.uniform(0.5, 1.0))
            out.append(
                Candidate((*cand.parts[:k], Part.of(part.module, params), *cand.parts[k + 1 :]))
            )
    return out


_ARRAYS = (*FastChain._ROW_ARRAYS, "_parent", "_placement", "limits", "effort", "_place_in")


@pytest.mark.parametrize("family", FAMILIES)
def test_a_chain_is_the_same_whatever_was_built_before(family: str) -> None:
    """A chain composed from its module sequence's cached plan and its segments' cached
    numbers has exactly the arrays, masses, bounds and shapes of one composed with every
    cache empty, whatever was built before it and in whatever order."""
    from modrobot.design import fastkin

    cands = _variants(family, 21)
    first = [FastChain.of(c) for c in cands]
    for cache in (fastkin._PLANS, fastkin._STATIC, fastkin._SHAPES, fastkin._SEGMENTS):
        cache.clear()
    again = [FastChain.of(c) for c in reversed(cands)][::-1]
    for a, b in zip(first, again, strict=True):
        for name in _ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert a.mass == b.mass and a.reach_bound == b.reach_bound
        assert a.reach_after_first == b.reach_after_first
        assert np.array_equal(a.first_joint, b.first_joint)
        for x, y in zip(a.shape_arrays, b.shape_arrays, strict=True):
            assert np.array_equal(np.asarray(x), np.asarray(y))


@pytest.mark.parametrize("family", FAMILIES)
def test_stacked_shapes_are_each_chains_own(family: str) -> None:
    """The shapes of chains of one module sequence stacked (one collider's) are, row by
    row, each chain's own, whichever chains are stacked with it."""
    by_sequence: dict[tuple[str, ...], list[FastChain]] = {}
    for cand in _variants(family, 31):
        by_sequence.setdefault(cand.modules, []).append(FastChain.of(cand))
    for chains in by_sequence.values():
        body, kinds, dims, place, radius, links = FastChain.shape_stack(chains)
        for r, chain in enumerate(chains):
            own = chain.shape_arrays
            assert np.array_equal(own[0], body) and own[1] == kinds and own[5] == links
            assert np.array_equal(own[2], dims[r]) and np.array_equal(own[4], radius[r])
            assert np.abs(own[3] - place[r]).max(initial=0.0) <= 1e-12


@pytest.mark.parametrize("family", FAMILIES)
def test_the_compiled_composition_is_numpys_to_rounding(family: str) -> None:
    """Joint placements, Rodrigues terms and first moments from the compiled composition
    equal those computed in NumPy from its own module placements to 1e-12 (the order of
    the sums may differ)."""
    for cand in _variants(family, 41)[:12]:
        chain = FastChain.of(cand)
        k = 0
        for m, (_, seg, _, at) in enumerate(chain._placed):
            assert np.array_equal(at, chain._place_in[m])
            for j in range(len(seg.joint_names)):
                want = at @ seg.placement[j] if seg.joint_parent[j] == 0 else seg.placement[j]
                assert np.abs(chain._placement[k] - want).max() <= 1e-12
                k += 1
        a = chain._axis
        skew = np.zeros((len(a), 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
        skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
        rp = chain._placement[:, :3, :3]
        assert np.abs(chain._rk1 - rp @ skew).max(initial=0.0) <= 1e-12
        assert np.abs(chain._rk2 - rp @ skew @ skew).max(initial=0.0) <= 1e-12
        assert np.abs(chain._raxis - np.einsum("kij,kj->ki", rp, a)).max(initial=0.0) <= 1e-12


@pytest.mark.parametrize("family", FAMILIES)
def test_a_stacked_model_is_each_chains_own_row_by_row(family: str) -> None:
    """Chains of one module sequence stacked (rows naming their chains in any order,
    repeated): every row array of row ``r`` is chain ``index[r]``'s own, and so are its
    body poses, tool frames, Jacobians and gravity torques; rows of it are the same."""
    rng = np.random.default_rng(51)
    by_sequence: dict[tuple[str, ...], list[FastChain]] = {}
    for cand in _variants(family, 51):
        by_sequence.setdefault(cand.modules, []).append(FastChain.of(cand))
    for chains in by_sequence.values():
        if len(chains) < 2:
            continue
        index = rng.integers(0, len(chains), 3 * len(chains))
        stacked = FastChain.stack(chains, index)
        q = np.concatenate([_configs(chains[k], rng, 1) for k in index])
        rot, pos = stacked.forward(q)
        r_tool, p_tool = stacked.tool(rot, pos)
        jac = stacked.jacobian(rot, pos, p_tool)
        torque = stacked.gravity(rot, pos, GRAVITY)
        for r, k in enumerate(index):
            own = chains[k]
            for name in FastChain._ROW_ARRAYS:
                assert np.array_equal(getattr(stacked, name)[r], getattr(own, name)), name
            o_rot, o_pos = own.forward(q[r : r + 1])
            o_r, o_p = own.tool(o_rot, o_pos)
            assert np.abs(rot[r] - o_rot[0]).max() <= 1e-12
            assert np.abs(p_tool[r] - o_p[0]).max() <= 1e-12
            assert np.abs(r_tool[r] - o_r[0]).max() <= 1e-12
            assert np.abs(jac[r] - own.jacobian(o_rot, o_pos, o_p)[0]).max() <= 1e-12
            assert np.abs(torque[r] - own.gravity(o_rot, o_pos, GRAVITY)[0]).max() <= 1e-9
        half = np.arange(0, len(index), 2)
        some = stacked.rows(half)
        for name in FastChain._ROW_ARRAYS:
            assert np.array_equal(getattr(some, name), getattr(stacked, name)[half]), name


def test_shapes_follow_each_candidates_parameters_not_its_module_sequence() -> None:
    """An adapter of radius 0 has no tube (no collision shape): chains of one module
    sequence with and without it have each their own shapes, whichever was built first,
    and are not stacked together."""
    from modrobot.design import fastkin

    def cand(radius: float) -> Candidate:
        parts = (Part("revolute"), Part.of("adapter", {"radius": radius}), Part("tool_flange"))
        return Candidate((Part("fixed_base"), *parts))

    for order in ((0.0, 0.03), (0.03, 0.0)):
        fastkin._SHAPES.clear()
        chains = {r: FastChain.of(cand(r)) for r in order}
        links = {r: chains[r].shape_arrays[5] for r in order}
        assert "adapter1_in" in links[0.03] and "adapter1_in" not in links[0.0]
        assert len(links[0.03]) == len(links[0.0]) + 1
        assert chains[0.0].layout_key != chains[0.03].layout_key
