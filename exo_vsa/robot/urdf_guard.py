"""Hardened pre-parse of a URDF: refuse a bad file before yourdfpy or Pinocchio sees it.

yourdfpy falls back to lxml's recover mode on any parse error, and Pinocchio's parser trusts
the numbers it reads, so a broken or hostile file could become a truncated or non-physical
model, and its memory grows steeply with the tree (300 joints take 2.7 GB, 5000 crash it).
:func:`check_urdf` parses the text once with a locked-down lxml parser (UTF-8 only, no DTD, no
entities, no network, no recovery, size and depth bounds), bounds the number of links, joints and
geometries, checks that the links form one tree, and checks every link (inertia, geometry,
meshes), joint and transmission; every refusal is a :class:`~exo_vsa.exceptions.URDFError` naming
the element.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
from lxml import etree

from exo_vsa.exceptions import URDFError

#: Largest URDF accepted [bytes]. The exoskeleton is ~10 kB, a UR5 ~15 kB.
MAX_URDF_BYTES = 2_000_000
#: Deepest element nesting accepted (a URDF needs 5: robot/link/inertial/inertia).
MAX_XML_DEPTH = 16
#: Most joints accepted. Pinocchio's URDF parser and model grow steeply with the tree (300
#: joints reached 2.7 GB, 5000 crashed it); our exoskeleton has 11 joints (4 actuated) and a UR5
#: 10, so 64 leaves room for any arm (a two-arm torso, a hand with fingers) while keeping a
#: hostile file far from those sizes.
MAX_JOINTS = 64
#: Most links accepted (a tree of :data:`MAX_JOINTS` joints has one more link).
MAX_LINKS = MAX_JOINTS + 1
#: Most ``<visual>`` plus ``<collision>`` elements accepted (each becomes a geometry object).
MAX_GEOMETRIES = 512
#: Joint types that need a ``<limit>`` (URDF specification: revolute and prismatic).
LIMITED_TYPES = frozenset({"revolute", "prismatic"})
#: Joint types of a fixed-base arm (``floating`` and ``planar`` would make a mobile base).
JOINT_TYPES = frozenset({"revolute", "continuous", "prismatic", "fixed"})
#: Relative tolerance of the inertia triangle inequality (principal moments).
TRIANGLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Transmission:
    """One ``<transmission>`` that drives a joint.

    Attributes:
        name: The transmission's name.
        joint: The joint it drives.
        actuator: The actuator's name (key of the sidecar TOML).
    """

    name: str
    joint: str
    actuator: str


@dataclass(frozen=True)
class CheckedURDF:
    """A URDF that passed :func:`check_urdf`.

    Attributes:
        xml: The URDF text, unchanged.
        root: The parsed ``<robot>`` element (hardened parse).
        transmissions: Transmissions in file order.
        joint_types: Joint name -> URDF type, in file order.
        links: Link names in file order.
    """

    xml: str
    root: etree._Element
    transmissions: tuple[Transmission, ...]
    joint_types: dict[str, str]
    links: tuple[str, ...]


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        recover=False,
        remove_comments=True,
        remove_pis=True,
    )


def parse_xml(text: str | bytes, source: str = "urdf") -> etree._Element:
    """Parse XML text with the hardened parser and return its root element.

    Args:
        text: The document.
        source: Name used in error messages (file name or ``"urdf"``).

    Raises:
        URDFError: DOCTYPE or entity declarations, size above :data:`MAX_URDF_BYTES`,
            nesting deeper than :data:`MAX_XML_DEPTH`, or any syntax error (never recovered).
    """
    data = text.encode("utf-8") if isinstance(text, str) else text
    if len(data) > MAX_URDF_BYTES:
        raise URDFError(source, f"file is {len(data)} bytes, above the {MAX_URDF_BYTES} bound")
    decode_utf8(data, source)
    upper = data.upper()
    if b"<!DOCTYPE" in upper or b"<!ENTITY" in upper:
        raise URDFError(source, "DOCTYPE/ENTITY declarations are refused (XXE, entity expansion)")
    try:
        root = etree.fromstring(data, parser=_parser())
    except etree.XMLSyntaxError as error:
        raise URDFError(source, f"XML syntax error, not recovered: {error}") from None
    if root.getroottree().docinfo.internalDTD is not None:  # pragma: no cover - caught above
        raise URDFError(source, "a DTD is refused")
    depth = _depth(root)
    if depth > MAX_XML_DEPTH:
        raise URDFError(source, f"element nesting depth {depth} above the {MAX_XML_DEPTH} bound")
    return root


def decode_utf8(data: bytes, source: str = "urdf") -> str:
    """Decode a URDF's bytes as UTF-8 (the only encoding accepted).

    Raises:
        URDFError: A byte sequence that is not UTF-8, naming its offset, or an XML declaration
            naming another encoding.
    """
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise URDFError(
            source, f"not UTF-8 text: byte {error.start} (0x{data[error.start]:02x}) {error.reason}"
        ) from None
    head = text[:200].lstrip("\ufeff").lstrip()
    if head.startswith("<?xml"):
        declaration = head[: head.find("?>") + 2].lower().replace("'", '"')
        if "encoding=" in declaration and not any(
            f'encoding="{name}"' in declaration for name in ("utf-8", "utf8", "us-ascii", "ascii")
        ):
            raise URDFError(source, f"declares a non-UTF-8 encoding: {declaration}")
    return text


def _depth(root: etree._Element) -> int:
    deepest = 0
    stack = [(root, 1)]
    while stack:
        element, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in element)
    return deepest


def _floats(element: str, text: str | None, count: int, what: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in (text or "").split()], dtype=float)
    except ValueError:
        raise URDFError(element, f"{what} = {text!r} is not {count} numbers") from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise URDFError(element, f"{what} = {text!r} must be {count} finite numbers")
    return values


def _attr_float(element: str, node: etree._Element, attr: str, what: str) -> float:
    raw = node.get(attr)
    if raw is None:
        raise URDFError(element, f"{what} is missing")
    try:
        value = float(raw)
    except ValueError:
        raise URDFError(element, f"{what} = {raw!r} is not a number") from None
    if not math.isfinite(value):
        raise URDFError(element, f"{what} = {raw!r} must be finite")
    return value


def _check_inertial(link: str, inertial: etree._Element) -> None:
    element = f"link '{link}'"
    mass_node = inertial.find("mass")
    if mass_node is None:
        raise URDFError(element, "inertial has no <mass>")
    mass = _attr_float(element, mass_node, "value", "mass")
    if mass < 0.0:
        raise URDFError(element, f"mass = {mass!r} kg must be > 0")
    origin = inertial.find("origin")
    if origin is not None:
        _floats(element, origin.get("xyz", "0 0 0"), 3, "inertial origin xyz")
        _floats(element, origin.get("rpy", "0 0 0"), 3, "inertial origin rpy")
    node = inertial.find("inertia")
    if node is None:
        raise URDFError(element, "inertial has no <inertia>")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (_attr_float(element, node, n, n) for n in names)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if mass == 0.0:
        # A declared massless frame link (mass 0 and a zero tensor, e.g. UR5's ee_link) is
        # accepted as "no inertia"; a zero mass carrying an inertia is refused.
        if np.any(tensor != 0.0):
            raise URDFError(element, "mass = 0.0 kg must be > 0 (it carries a non-zero inertia)")
        return
    moments = np.linalg.eigvalsh(tensor)
    if moments[0] <= 0.0:
        raise URDFError(
            element, f"inertia is not positive definite (principal moments {moments} kg·m²)"
        )
    scale = TRIANGLE_TOLERANCE * moments[2]
    if moments[0] + moments[1] < moments[2] - scale:
        raise URDFError(
            element,
            f"inertia breaks the triangle inequality (principal moments {moments} kg·m²)",
        )


def _check_joint(joint: etree._Element) -> tuple[str, str]:
    name = joint.get("name")
    if not name:
        raise URDFError("joint", "a joint has no name")
    element = f"joint '{name}'"
    kind = joint.get("type", "")
    if kind not in JOINT_TYPES:
        raise URDFError(
            element, f"type {kind!r} is not supported (fixed-base arms: {sorted(JOINT_TYPES)})"
        )
    for tag in ("parent", "child"):
        node = joint.find(tag)
        if node is None or not node.get("link"):
            raise URDFError(element, f"missing <{tag} link=...>")
    origin = joint.find("origin")
    if origin is not None:
        _floats(element, origin.get("xyz", "0 0 0"), 3, "origin xyz")
        _floats(element, origin.get("rpy", "0 0 0"), 3, "origin rpy")
    if kind in ("revolute", "continuous", "prismatic"):
        axis_node = joint.find("axis")
        axis = _floats(element, "1 0 0" if axis_node is None else axis_node.get("xyz"), 3, "axis")
        if float(np.linalg.norm(axis)) < 1e-12:
            raise URDFError(element, f"axis = {axis.tolist()} is zero")
    limit = joint.find("limit")
    if limit is not None and kind in ("revolute", "prismatic", "continuous"):
        if kind != "continuous":
            lower = (
                _attr_float(element, limit, "lower", "lower limit")
                if "lower" in limit.attrib
                else 0.0
            )
            upper = (
                _attr_float(element, limit, "upper", "upper limit")
                if "upper" in limit.attrib
                else 0.0
            )
            if lower > upper:
                raise URDFError(element, f"lower limit {lower!r} is above upper limit {upper!r}")
        effort = _attr_float(element, limit, "effort", "effort limit")
        velocity = _attr_float(element, limit, "velocity", "velocity limit")
        if effort <= 0.0:
            raise URDFError(element, f"effort limit = {effort!r} must be > 0")
        if velocity <= 0.0:
            raise URDFError(element, f"velocity limit = {velocity!r} must be > 0")
    elif kind in LIMITED_TYPES:
        raise URDFError(element, f"a {kind} joint needs a <limit> (lower, upper, effort, velocity)")
    return name, kind


def _positive(element: str, node: etree._Element, attr: str, what: str) -> float:
    value = _attr_float(element, node, attr, what)
    if value <= 0.0:
        raise URDFError(element, f"{what} = {value!r} m must be > 0")
    return value


def _check_geometry(link: str, link_node: etree._Element) -> None:
    """Every visual and collision shape has finite, positive sizes (Pinocchio trusts them)."""
    for tag in ("visual", "collision"):
        for index, node in enumerate(link_node.findall(tag)):
            element = f"link '{link}' {tag} {index}"
            geometry = node.find("geometry")
            if geometry is None or len(geometry) == 0:
                raise URDFError(element, "has no <geometry> shape")
            for shape in geometry:
                kind = shape.tag
                if kind == "box":
                    size = _floats(element, shape.get("size"), 3, "box size")
                    if np.any(size <= 0.0):
                        raise URDFError(element, f"box size = {size.tolist()} m must be > 0")
                elif kind in ("cylinder", "capsule"):
                    _positive(element, shape, "radius", f"{kind} radius")
                    _positive(element, shape, "length", f"{kind} length")
                elif kind == "sphere":
                    _positive(element, shape, "radius", "sphere radius")
                elif kind == "mesh":
                    scale = _floats(element, shape.get("scale", "1 1 1"), 3, "mesh scale")
                    if np.any(scale <= 0.0):
                        raise URDFError(element, f"mesh scale = {scale.tolist()} must be > 0")
                else:
                    raise URDFError(
                        element, f"<{kind}> is not a shape (box, cylinder, sphere, capsule, mesh)"
                    )


def _check_counts(root: etree._Element, source: str) -> None:
    """Bound the tree before anything else walks it (module docstring: Pinocchio's memory)."""
    for tag, bound in (("joint", MAX_JOINTS), ("link", MAX_LINKS)):
        count = len(root.findall(tag))
        if count > bound:
            raise URDFError(source, f"{count} <{tag}> elements, above the {bound} bound")
    geometries = len(root.findall("link/visual")) + len(root.findall("link/collision"))
    if geometries > MAX_GEOMETRIES:
        raise URDFError(
            source, f"{geometries} visual/collision elements, above the {MAX_GEOMETRIES} bound"
        )


def _check_tree(source: str, links: list[str], joints: list[etree._Element]) -> None:
    """The links form one tree: unique names, known ends, one root, one parent each, no cycle."""
    if not links:
        raise URDFError(source, "the robot has no <link>: an empty robot")
    known = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for joint in joints:
        name = joint.get("name", "?")
        parent = joint.find("parent").get("link", "")  # type: ignore[union-attr]
        child = joint.find("child").get("link", "")  # type: ignore[union-attr]
        for end, link in (("parent", parent), ("child", child)):
            if link not in known:
                raise URDFError(f"joint '{name}'", f"{end} link '{link}' is not a <link>")
        if parent == child:
            raise URDFError(f"joint '{name}'", f"joins link '{parent}' to itself (a cycle)")
        if child in parent_of:
            raise URDFError(
                f"link '{child}'",
                f"is the child of two joints ('{parent_of[child]}' and '{name}'): not a tree",
            )
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = [link for link in links if link not in parent_of]
    if not roots:
        raise URDFError(source, "every link has a parent joint: the joints form a cycle")
    if len(roots) > 1:
        raise URDFError(
            f"link '{roots[1]}'",
            f"is a second root (roots: {roots}): the links must form one tree",
        )
    reached, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in children.get(stack.pop(), []):
            if child not in reached:
                reached.add(child)
                stack.append(child)
    unreached = [link for link in links if link not in reached]
    if unreached:
        raise URDFError(
            f"link '{unreached[0]}'", f"is not reachable from root '{roots[0]}': a joint cycle"
        )


def _within(path: Path, roots: Sequence[Path]) -> bool:
    resolved = path.resolve()
    return any(resolved.is_relative_to(root.resolve()) for root in roots)


def package_folder(urdf_path: Path) -> Path:
    """The URDF's package folder: nearest ancestor holding ``package.xml``, else its folder.

    Args:
        urdf_path: Path of the URDF file.
    """
    folder = urdf_path.resolve().parent
    for candidate in (folder, *folder.parents):
        if (candidate / "package.xml").is_file():
            return candidate
    return folder


def _check_mesh(filename: str, link: str, base_dir: Path | None, roots: Sequence[Path]) -> None:
    element = f"link '{link}'"
    parsed = urlparse(filename)
    if parsed.scheme == "package":
        package, rest = parsed.netloc, parsed.path.lstrip("/")
        if ".." in Path(rest).parts:
            raise URDFError(element, f"mesh {filename!r} escapes its package with '..'")
        for root in roots:
            for candidate in (root / package / rest, root / rest):
                if candidate.exists() and not _within(candidate, roots):
                    raise URDFError(element, f"mesh {filename!r} resolves outside the roots")
        return
    if parsed.scheme not in ("", "file"):
        raise URDFError(element, f"mesh {filename!r}: only package://, file:// or paths")
    raw = parsed.path if parsed.scheme == "file" else filename
    path = Path(raw)
    if not path.is_absolute():
        if base_dir is None:
            raise URDFError(element, f"relative mesh {filename!r} needs the URDF's folder")
        path = base_dir / path
    if not _within(path, roots):
        allowed = ", ".join(str(r) for r in roots) or "none"
        raise URDFError(element, f"mesh {filename!r} is outside the allowed roots ({allowed})")


def check_urdf(
    text: str | bytes,
    urdf_path: Path | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
) -> CheckedURDF:
    """Parse and check a URDF; return it with its transmissions, or raise :class:`URDFError`.

    Checks: hardened parse (:func:`parse_xml`, UTF-8 only); at most :data:`MAX_LINKS` links,
    :data:`MAX_JOINTS` joints and :data:`MAX_GEOMETRIES` shapes; the links form one tree (unique
    names, every joint's ends declared, one root, one parent per link, no cycle); every shape has
    finite positive sizes (box, cylinder, sphere, mesh scale); every ``<inertial>`` has a
    positive finite mass and a positive-definite inertia obeying the triangle inequality (a mass
    of exactly 0 with an all-zero tensor declares a massless frame link and is accepted); every
    moving joint has a finite non-zero axis, lower <= upper, effort > 0 and velocity > 0, and
    revolute and prismatic joints have a ``<limit>``; every transmission names an existing
    revolute joint; every mesh lies inside the allowed roots (the URDF's package folder and
    ``package_dirs``; ``package://`` URIs may not climb out with ``..``).

    Args:
        text: The URDF document.
        urdf_path: Its path on disk, if any (for relative meshes and the package folder).
        package_dirs: Extra folders meshes may live in.
    """
    source = urdf_path.name if urdf_path is not None else "urdf"
    root = parse_xml(text, source)
    if root.tag != "robot":
        raise URDFError(source, f"root element is <{root.tag}>, expected <robot>")
    _check_counts(root, source)
    roots = [Path(p) for p in package_dirs]
    base_dir = None
    if urdf_path is not None:
        roots.insert(0, package_folder(urdf_path))
        base_dir = urdf_path.resolve().parent
    links: list[str] = []
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise URDFError("link", "a link has no name")
        if name in links:
            raise URDFError(f"link '{name}'", "is declared twice")
        links.append(name)
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(name, inertial)
        _check_geometry(name, link)
        for mesh in link.iter("mesh"):
            _check_mesh(mesh.get("filename", ""), name, base_dir, roots)
    joint_types: dict[str, str] = {}
    joints = root.findall("joint")
    for joint in joints:
        name, kind = _check_joint(joint)
        if name in joint_types:
            raise URDFError(f"joint '{name}'", "is declared twice")
        joint_types[name] = kind
    _check_tree(source, links, joints)
    transmissions = []
    for node in root.findall("transmission"):
        name = node.get("name", "?")
        joint_node = node.find("joint")
        actuator_node = node.find("actuator")
        if joint_node is None or not joint_node.get("name"):
            raise URDFError(f"transmission '{name}'", "names no <joint>")
        joint = joint_node.get("name", "")
        if joint not in joint_types:
            raise URDFError(f"transmission '{name}'", f"names joint '{joint}' that does not exist")
        if joint_types[joint] != "revolute":
            raise URDFError(
                f"joint '{joint}'",
                f"is actuated by transmission '{name}' but is {joint_types[joint]}, not revolute",
            )
        actuator = actuator_node.get("name", "") if actuator_node is not None else ""
        transmissions.append(Transmission(name, joint, actuator or f"{joint}_vsa"))
    text_str = decode_utf8(text, source) if isinstance(text, bytes) else text
    return CheckedURDF(text_str, root, tuple(transmissions), joint_types, tuple(links))
