"""The URDF XML as data: links (their ``<inertial>``), joints (type, ends, origin, axis,
mimic, ``<limit>``), read with ``xml.etree.ElementTree`` only (no meshes, no ROS); every
error a one-line :class:`ModelError` naming the element (``joint[NAME]``, ``link[NAME]``)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fields import ModelError, Reader
from ..rotations import Matrix, urdf_rpy

KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass
class Inertial:
    mass: float
    com: np.ndarray        # centroid in the link frame
    inertia: np.ndarray    # about the centroid, link frame axes


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    R: np.ndarray          # origin rotation (joint frame in parent link frame)
    p: np.ndarray          # origin translation
    axis: np.ndarray
    mimic: str | None
    velocity: float | None = None     # <limit velocity>, rad/s
    effort: float | None = None       # <limit effort>, N m
    lower: float | None = None        # <limit lower upper>, rad
    upper: float | None = None


class Urdf:
    def __init__(self, path: Path, data: bytes):
        self.path = path
        self.rd = Reader(path)
        try:
            root = ET.fromstring(data)
        except ET.ParseError as e:
            raise ModelError(path, "(xml)", f"bad XML: {e}") from None
        if root.tag != "robot":
            raise ModelError(path, "(xml)", f"root element is <{root.tag}>, expected <robot>")
        self.robot = root.get("name") or ""
        self.links: dict[str, Inertial | None] = {}
        for el in root.findall("link"):
            name = el.get("name")
            if not name:
                raise self.fail("link", "a <link> has no name")
            if name in self.links:
                raise self.fail(f"link[{name}]", "duplicate link name")
            self.links[name] = self._inertial(el, f"link[{name}]")
        if not self.links:
            raise self.fail("robot", "no <link> elements")
        self.joints: dict[str, Joint] = {}
        for el in root.findall("joint"):
            j = self._joint(el)
            if j.name in self.joints:
                raise self.fail(f"joint[{j.name}]", "duplicate joint name")
            self.joints[j.name] = j

    def fail(self, field_: str, message: str) -> ModelError:
        return ModelError(self.path, field_, message)

    def floats(self, text: str | None, field_: str, n: int, default: list[float] | None = None) -> Matrix:
        if text is None:
            if default is None:
                raise self.fail(field_, "missing")
            return np.array(default, dtype=float)
        parts = text.split()
        try:
            vals = [float(t) for t in parts]
        except ValueError:
            raise self.fail(field_, f"cannot read {text.strip()[:40]!r} as {n} number(s)") from None
        if len(vals) != n:
            raise self.fail(field_, f"expected {n} number(s), got {len(vals)} in {text.strip()[:40]!r}")
        if not all(math.isfinite(v) for v in vals):
            raise self.fail(field_, f"numbers must be finite, got {text.strip()[:40]!r}")
        return np.asarray(np.array(vals, dtype=float) + 0.0, dtype=np.float64)

    def origin(self, el: ET.Element, field_: str) -> tuple[np.ndarray, np.ndarray]:
        o = el.find("origin")
        if o is None:
            return np.eye(3), np.zeros(3)
        xyz = self.floats(o.get("xyz"), f"{field_}.origin.xyz", 3, default=[0.0, 0.0, 0.0])
        rpy = self.floats(o.get("rpy"), f"{field_}.origin.rpy", 3, default=[0.0, 0.0, 0.0])
        return urdf_rpy(rpy), xyz

    def _inertial(self, link: ET.Element, field_: str) -> Inertial | None:
        el = link.find("inertial")
        if el is None:
            return None
        f = f"{field_}.inertial"
        m_el = el.find("mass")
        if m_el is None:
            raise self.fail(f"{f}.mass", "missing")
        mass = float(self.floats(m_el.get("value"), f"{f}.mass", 1)[0])
        if mass < 0.0:
            raise self.fail(f"{f}.mass", f"must not be negative, got {mass!r}")
        i_el = el.find("inertia")
        if i_el is None:
            raise self.fail(f"{f}.inertia", "missing")
        v = {k: float(self.floats(i_el.get(k), f"{f}.inertia.{k}", 1)[0])
             for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        I = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                      [v["ixy"], v["iyy"], v["iyz"]],
                      [v["ixz"], v["iyz"], v["izz"]]])
        R, p = self.origin(el, f)
        return Inertial(mass, p, R @ I @ R.T)

    def _joint(self, el: ET.Element) -> Joint:
        name = el.get("name")
        if not name:
            raise self.fail("joint", "a <joint> has no name")
        f = f"joint[{name}]"
        jtype = el.get("type")
        if jtype is None:
            raise self.fail(f"{f}.type", "missing")
        if jtype not in KNOWN_TYPES:
            raise self.fail(f"{f}.type", f"unknown joint type {jtype!r} (URDF: {', '.join(KNOWN_TYPES)})")
        ends: dict[str, str] = {}
        for tag in ("parent", "child"):
            e = el.find(tag)
            if e is None or not e.get("link"):
                raise self.fail(f"{f}.{tag}", f"missing <{tag} link=...>")
            if e.get("link") not in self.links:
                raise self.fail(f"{f}.{tag}", f"unknown link {e.get('link')!r}")
            ends[tag] = str(e.get("link"))
        R, p = self.origin(el, f)
        a_el = el.find("axis")
        axis = self.floats(None if a_el is None else a_el.get("xyz"), f"{f}.axis.xyz", 3,
                           default=[1.0, 0.0, 0.0])
        norm = float(np.linalg.norm(axis))
        if jtype in ("revolute", "continuous", "prismatic") and not norm > 0.0:
            raise self.fail(f"{f}.axis.xyz", "the axis must not be zero")
        if norm > 0.0:
            axis = axis / norm
        mimic = el.find("mimic")
        if mimic is not None and not mimic.get("joint"):
            raise self.fail(f"{f}.mimic", "missing joint=...")
        lim = el.find("limit")
        limit = {}
        if lim is not None:
            for key in ("velocity", "effort", "lower", "upper"):
                if lim.get(key) is not None:
                    limit[key] = float(self.floats(lim.get(key), f"{f}.limit.{key}", 1)[0])
        return Joint(name, jtype, ends["parent"], ends["child"], R, p, axis,
                      None if mimic is None else mimic.get("joint"), **limit)
