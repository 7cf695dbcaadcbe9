"""The robot's link pairs that need no collision check, found as MoveIt's setup assistant does.

A pair of robot links is disabled when it is adjacent (on one rigid body, on consecutive joints,
or a moving link and the fixed link it hangs from), always in collision, or never in collision
over random configurations.  Pairs across the two arms, and an arm against a cell-file obstacle,
are never disabled: those are the collisions a dual-arm plan must see.  A cell file that names no
SRDF gets its pairs this way, sampled once and cached; ``scripts/gen_srdf.py`` writes them out.
"""

from __future__ import annotations

import dataclasses
import itertools
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Protocol

import numpy as np
import pinocchio as pin

from ..files.cache import cached_arrays
from .config import cell_digest
from .robot import RobotModel


class CollisionModel(Protocol):
    """What the disabled pairs are worked out from: the collision checker's model (``cell.collision``, which asks
    for them while it is built, so this module cannot import it)."""

    robot: RobotModel
    model: pin.Model  # the collision model's kinematic tree (the tool and cable as free flyers)
    geom: pin.GeometryModel
    body: dict[int, str]  # geometry index -> the link (or scene body) it belongs to
    owner: dict[str, str]  # link -> the arm it moves with
    pieces: set[int]  # the convex pieces of decomposed links: the cable meets them; links meet each other's hulls


SAMPLES = 10000  # MoveIt's setup assistant's default
SEED = 0


def read_disabled_pairs(srdf_path: Path | str) -> set[frozenset]:
    root = ET.parse(srdf_path).getroot()
    pairs = {frozenset((d.get("link1"), d.get("link2"))) for d in root.iter("disable_collisions")}
    return {pair for pair in pairs if None not in pair}  # an entry without both links disables nothing


def _parent_links(urdf_xml: str) -> dict[str, str]:
    root = ET.fromstring(urdf_xml)
    return {j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")}


def _mounts(checker: CollisionModel, parents: dict[str, str]) -> dict[str, set[str]]:
    """Per arm, the fixed links its first joint hangs from (its base, a shared torso): the only
    fixed links a pair with that arm's moving links may be disabled against."""
    joints = {j.get("name"): j.find("parent").get("link") for j in ET.fromstring(checker.robot.urdf_xml).findall("joint")}
    out = {}
    for arm, config in checker.robot.config.arms.items():
        link, chain = joints[config.joints[0]], set()
        while link is not None and link not in chain:
            chain.add(link)
            link = parents.get(link)
        out[arm] = chain
    return out


def _checked_always(checker: CollisionModel, mounts: dict[str, set[str]], a: str, b: str) -> bool:
    """Pairs never disabled: across the arms, and an arm against a fixed body not its own mount."""
    owner_a, owner_b = checker.owner.get(a), checker.owner.get(b)
    if owner_a is not None and owner_b is not None:
        return owner_a != owner_b
    arm, fixed = (owner_a, b) if owner_a is not None else (owner_b, a)
    return arm is None or fixed not in mounts[arm]


def _adjacent(checker: CollisionModel, parents: dict[str, str], ga: int, gb: int) -> bool:
    objs, model = checker.geom.geometryObjects, checker.model
    ja, jb = objs[ga].parentJoint, objs[gb].parentJoint
    a, b = checker.body[ga], checker.body[gb]
    if ja and jb:
        return ja == jb or model.parents[ja] == jb or model.parents[jb] == ja
    return parents.get(a) == b or parents.get(b) == a


def _collision_counts(checker: CollisionModel, pairs: list[tuple[int, int]], samples: int, seed: int) -> np.ndarray:
    model, geom = checker.model, checker.geom.copy()
    for a, b in pairs:
        geom.addCollisionPair(pin.CollisionPair(a, b))
    data, gdata = model.createData(), pin.GeometryData(geom)
    robot = checker.robot
    lower = np.concatenate([robot.limits(arm)[0] for arm in robot.arms])
    upper = np.concatenate([robot.limits(arm)[1] for arm in robot.arms])
    rng = np.random.default_rng(seed)
    q = pin.neutral(model)
    hits = np.zeros(len(pairs), dtype=int)
    for _ in range(samples):
        q[: robot.nq] = rng.uniform(lower, upper)
        pin.computeCollisions(model, data, geom, gdata, q, False)
        hits += [r.isCollision() for r in gdata.collisionResults]
    return hits


def sample_disabled_pairs(checker: CollisionModel, samples: int = SAMPLES, seed: int = SEED) -> list[tuple[str, str, str]]:
    """(link1, link2, reason) of every pair that need not be checked."""
    parents = _parent_links(checker.robot.urdf_xml)
    mounts = _mounts(checker, parents)
    # Hulls only: a link pair is checked hull to hull, and a piece pair that never meets says nothing of the hulls.
    links = [g for g, body in checker.body.items() if (body in parents or body in checker.owner) and g not in checker.pieces]
    pairs = [
        (a, b)
        for a, b in itertools.combinations(links, 2)
        if checker.body[a] != checker.body[b] and not _checked_always(checker, mounts, checker.body[a], checker.body[b])
    ]
    hits = _collision_counts(checker, pairs, samples, seed)
    out = []
    for (a, b), n in zip(pairs, hits):
        if _adjacent(checker, parents, a, b):
            reason = "Adjacent"
        elif n == samples:
            reason = "Always"
        elif n == 0:
            reason = "Never"
        else:
            continue
        out.append((checker.body[a], checker.body[b], reason))
    return out


def srdf_text(name: str, rows: list[tuple[str, str, str]], header: str) -> str:
    lines = [f'  <disable_collisions link1="{a}" link2="{b}" reason="{r}"/>' for a, b, r in rows]
    return "\n".join(['<?xml version="1.0"?>', header, f'<robot name="{name}">', *lines, "</robot>", ""])


def disabled_pairs(checker: CollisionModel) -> set[frozenset]:
    """The cell's SRDF pairs (those it may skip), or (no SRDF) the sampled ones, cached by the cell's digest."""
    scene = checker.robot.config
    if scene.srdf is not None:
        # An SRDF written for other uses (MoveIt's Baxter file disables 53 pairs across the arms) keeps
        # only the pairs this planner may skip: never across the arms or against an obstacle.
        mounts = _mounts(checker, _parent_links(checker.robot.urdf_xml))
        return {pair for pair in read_disabled_pairs(scene.srdf) if len(pair) == 2 and not _checked_always(checker, mounts, *sorted(pair))}

    def compute() -> dict[str, np.ndarray]:
        rows = sample_disabled_pairs(checker)
        return {"pairs": np.array([(a, b) for a, b, _ in rows], dtype=str).reshape(-1, 2)}

    # The link pairs depend on the cell's files, not on values a --set grid puts over them.
    data = cached_arrays("srdf", f"{cell_digest(dataclasses.replace(scene, overrides=()))}:{SAMPLES}:{SEED}", compute)
    return {frozenset(map(str, row)) for row in data["pairs"]}
