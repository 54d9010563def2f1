"""Random MJCF kinematic trees for backend tests.

The trees exercise what the backends must map exactly: branching, hinge, slide
and ball joints, bodies with two joints (massless intermediate links in
Pinocchio) or none (welded), joint anchors off the body origin, joint ``ref``
offsets, arbitrary axes (and unit axes, Pinocchio's aligned joints), CoMs off
the body origin with full inertia tensors or geom-inferred inertia, armature,
damping, limits and sites.
"""

from __future__ import annotations

import numpy as np


def _fmt(values) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(values))


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _inertial(rng: np.random.Generator) -> str:
    mass = rng.uniform(0.5, 20.0)
    a, b, c = rng.uniform(0.1, 1.0, size=3)
    # a solid box's moments always satisfy the triangle inequality
    moments = mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = _random_rotation(rng)
    I = (R * moments) @ R.T
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    pos = rng.normal(scale=0.3, size=3)
    return f'<inertial pos="{_fmt(pos)}" mass="{mass:.17g}" fullinertia="{_fmt(full)}"/>'


def _geoms(rng: np.random.Generator) -> str:
    box = rng.uniform(0.05, 0.4, size=3)
    capsule = (rng.uniform(0.02, 0.1), rng.uniform(0.1, 0.5))
    return (
        f'<geom type="box" size="{_fmt(box)}" pos="{_fmt(rng.normal(scale=0.3, size=3))}" '
        f'density="{rng.uniform(100, 3000):.17g}"/>'
        f'<geom type="capsule" size="{_fmt(capsule)}" pos="{_fmt(rng.normal(scale=0.3, size=3))}" '
        f'euler="{_fmt(rng.uniform(-90, 90, size=3))}" density="{rng.uniform(100, 3000):.17g}"/>'
    )


def _joint(rng: np.random.Generator, name: str, jtype: str) -> str:
    attrs = [f'name="{name}"', f'type="{jtype}"', f'pos="{_fmt(rng.normal(scale=0.2, size=3))}"']
    if jtype != "ball":
        axis = np.eye(3)[rng.integers(3)] if rng.random() < 0.3 else rng.normal(size=3)
        attrs.append(f'axis="{_fmt(axis)}"')
        if rng.random() < 0.3:
            ref = rng.uniform(-20, 20) if jtype == "hinge" else rng.uniform(-0.2, 0.2)
            attrs.append(f'ref="{ref:.17g}"')
        if rng.random() < 0.5:
            draws = (rng.uniform(-120, 120, size=2) if jtype == "hinge"
                     else rng.uniform(-1, 1, size=2))
            lo, hi = np.sort(draws)
            attrs.append(f'range="{lo:.17g} {hi:.17g}"')
    attrs.append(f'armature="{rng.uniform(0, 0.5):.17g}"')
    attrs.append(f'damping="{rng.uniform(0, 2):.17g}"')
    return f"<joint {' '.join(attrs)}/>"


def random_tree_xml(n_bodies: int, seed: int, free_root: bool = True, n_roots: int = 1) -> str:
    """MJCF text of a random tree of ``n_bodies`` bodies under ``n_roots`` roots.

    With ``free_root`` each root has a free joint; otherwise the first root is
    welded to the world (static, with mass) and the others hang on hinges.
    """
    rng = np.random.default_rng(seed)
    parent = [-1] * n_roots + [
        int(rng.integers(max(0, i - 6), i)) for i in range(n_roots, n_bodies)]
    children: dict[int, list[int]] = {i: [] for i in range(-1, n_bodies)}
    for i, p in enumerate(parent):
        children[p].append(i)

    def joints_of(i: int) -> list[str]:
        if parent[i] < 0:
            if free_root:
                # MuJoCo ignores a free joint's anchor; armature on it is a convention trap
                return [
                    f'<joint name="j{i}" type="free" pos="{_fmt(rng.normal(scale=0.2, size=3))}" '
                    f'armature="{rng.uniform(0, 0.5):.17g}"/>'
                ]
            return [] if i == 0 else [_joint(rng, f"j{i}", "hinge")]
        u = rng.random()
        if u < 0.15:
            return []
        if u < 0.25:
            return [_joint(rng, f"j{i}", "ball")]
        if u < 0.45:
            pair = [("hinge", "hinge"), ("hinge", "slide"), ("slide", "hinge")][rng.integers(3)]
            return [_joint(rng, f"j{i}_{k}", t) for k, t in enumerate(pair)]
        return [_joint(rng, f"j{i}", "hinge" if rng.random() < 0.6 else "slide")]

    def body(i: int) -> str:
        quat = rng.normal(size=4)
        parts = [f'<body name="b{i}" pos="{_fmt(rng.normal(scale=0.5, size=3))}" '
                 f'quat="{_fmt(quat)}">']
        parts += joints_of(i)
        parts.append(_inertial(rng) if rng.random() < 0.7 else _geoms(rng))
        for k in range(int(rng.integers(0, 3))):
            parts.append(
                f'<site name="s{i}_{k}" pos="{_fmt(rng.normal(scale=0.3, size=3))}" '
                f'quat="{_fmt(rng.normal(size=4))}"/>'
            )
        parts += [body(c) for c in children[i]]
        parts.append("</body>")
        return "\n".join(parts)

    tree = "\n".join(body(r) for r in children[-1])
    return (f"<mujoco>\n<option gravity='0 0 -9.81'/>\n"
            f"<worldbody>\n{tree}\n</worldbody>\n</mujoco>\n")
