"""Reading URDF files safely and checking that they describe a physically valid robot.

Parsing is strict (malformed XML is an error, never "recovered"), entities are not expanded and
nothing is fetched from the network. yourdfpy turns the XML into its dataclass model, which the
rest of mmrbd edits (composition, renaming, locking wheels) before Pinocchio builds the dynamics.

xacro files (``*.xacro``, or XML text with ``<xacro:...>`` elements or ``${...}``) are expanded
first with xacrodoc, which needs no ROS install. ``$(find pkg)`` looks in the same folders as
``package://`` mesh URIs (see :func:`mmrbd.compose.package_search_dirs`). The *expanded* XML then
goes through every check a plain URDF does (size, element count, no DTD or entities, meshes
confined to their package). A xacro file is a small program: xacro evaluates its ``${...}``
expressions in a restricted evaluator (no names starting with ``__``); its includes are parsed by
Python's expat, which does not fetch external entities and (expat ≥ 2.4.1) stops entity bombs.
The top-level file is refused if it declares a DTD, as a URDF is.
"""

from __future__ import annotations

import io
import math
import os
import re
import threading
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy
from lxml import etree

from .errors import URDFError

__all__ = [
    "INERTIA_TOLERANCE", "MAX_URDF_BYTES", "UrdfSource", "expand_xacro", "read_urdf",
    "validate_urdf",
]

#: Refuse URDF files larger than this [bytes]: a real robot's URDF is well below 10 MB.
MAX_URDF_BYTES = 20 * 1024 * 1024
#: Refuse URDFs with more links or joints than this.
MAX_ELEMENTS = 5000
#: Largest accepted violation of positive semi-definiteness / the triangle inequality [kg m²].
INERTIA_TOLERANCE = 1e-6

_MOVING = ("revolute", "continuous", "prismatic")
_XACRO_ARG = re.compile(rb"""<xacro:arg\b[^>]*?\bname\s*=\s*["']([^"']+)["']""")
_XACRO_LOCK = threading.Lock()  # xacro and xacrodoc keep module-level state
_KNOWN_TYPES = (*_MOVING, "fixed", "floating", "planar")


class UrdfSource:
    """A parsed URDF and where it came from (``path`` is None for XML passed as a string)."""

    __slots__ = ("label", "path", "robot", "xacro_args")

    def __init__(self, robot: yourdfpy.Robot, label: str, path: Path | None,
                 xacro_args: frozenset[str] = frozenset()) -> None:
        self.robot = robot
        self.label = label
        self.path = path
        #: the ``<xacro:arg>`` names the xacro source (and its includes) declares
        self.xacro_args = xacro_args

    @property
    def directory(self) -> Path | None:
        return self.path.parent if self.path is not None else None


def _looks_like_xml(text: str) -> bool:
    return text.lstrip().startswith("<")


def _refuse_dtd(data: bytes, label: str) -> None:
    if b"<!ENTITY" in data or b"<!entity" in data:
        raise URDFError("DTDs and XML entities are not allowed in a URDF", label)


def _package_roots(package_dirs: Sequence[Path], near: Path | None) -> dict[str, str]:
    """``{package name: folder}`` for ``$(find pkg)``, in the order ``package://`` URIs are
    searched: ``d/pkg`` or ``d`` itself (when named ``pkg``) for each ``d`` in ``package_dirs``,
    then the xacro file's ancestors."""
    found: dict[str, str] = {}
    for d in package_dirs:
        if d.is_dir():
            found.setdefault(d.name, str(d.resolve()))
            for sub in sorted(d.iterdir()):
                if sub.is_dir():
                    found.setdefault(sub.name, str(sub.resolve()))
    if near is not None:
        for p in near.parents:
            found.setdefault(p.name, str(p))
    return found


def expand_xacro(
    text: bytes,
    label: str,
    *,
    path: Path | None = None,
    args: Mapping[str, Any] | None = None,
    package_dirs: Sequence[Path] = (),
) -> tuple[bytes, frozenset[str]]:
    """Expand a xacro document into URDF XML (bytes), without ROS; also returns the names of
    the ``<xacro:arg>`` s that it and its included files declare.

    Args:
        text: the xacro XML (the top-level file's content; refused if it declares a DTD).
        label: where it came from, for error messages.
        path: the file it was read from: its folder anchors relative ``xacro:include`` paths.
        args: ``<xacro:arg>`` values, as on the xacro command line ``name:=value``.
        package_dirs: folders that ``$(find pkg)`` looks in.

    Raises:
        URDFError: the xacro fails to expand (the message is xacro's: an undefined property or
            arg, a missing include, an unknown package, malformed XML...).
    """
    _refuse_dtd(text, label)
    if args is not None and not isinstance(args, Mapping):
        raise URDFError(
            f"xacro_args must be a mapping {{name: value}}, received {type(args).__name__}", label
        )
    mappings = {str(k): str(v) for k, v in (args or {}).items()}
    import xacro
    import xacrodoc
    from xacrodoc import packages

    with _XACRO_LOCK:
        packages.reset()
        packages.update_package_cache(_package_roots(package_dirs, path))
        xacro.init_stacks(str(path) if path is not None else None)
        xacro.all_includes.clear()
        try:
            doc = xacrodoc.XacroDoc.from_string(
                text.decode("utf-8"), subargs=mappings, resolve_packages=False
            )
            out = doc.dom.toxml()
            sources = [text, *(Path(f).read_bytes() for f in set(xacro.all_includes))]
        except Exception as exc:  # xacro raises XacroException, ExpatError, KeyError, ...
            raise URDFError(f"xacro expansion failed: {type(exc).__name__}: {exc}",
                            label) from None
        finally:
            xacro.init_stacks(None)
            packages.reset()
    declared = frozenset(m.decode() for src in sources for m in _XACRO_ARG.findall(src))
    return out.encode("utf-8"), declared


def _is_xacro(data: bytes, path: Path | None, args: Mapping[str, Any] | None) -> bool:
    """A ``.xacro`` file, xacro args given, or text using xacro elements or substitutions (a
    URDF generated by xacro often keeps the ``xmlns:xacro`` declaration, and nothing else)."""
    if (path is not None and path.suffix == ".xacro") or b"<xacro:" in data or bool(args):
        return True
    return b"xmlns:xacro" in data and (b"${" in data or b"$(" in data)


def read_urdf(
    urdf: str | os.PathLike[str] | UrdfSource,
    what: str = "urdf",
    *,
    xacro_args: Mapping[str, Any] | None = None,
    package_dirs: Sequence[Path] = (),
) -> UrdfSource:
    """Read and validate a URDF given as a path, as XML text (a ``robot_description``
    string), or as a xacro file or text (expanded by :func:`expand_xacro` first).

    An already-read :class:`UrdfSource` is returned as it is.

    Raises:
        URDFError: the file is missing or too large, the XML is malformed or uses entities,
            the root element is not ``<robot>``, the xacro does not expand, or
            :func:`validate_urdf` finds a problem.
    """
    if isinstance(urdf, UrdfSource):
        return urdf
    path: Path | None = None
    if isinstance(urdf, str) and _looks_like_xml(urdf):
        data = urdf.encode("utf-8")
        label = f"<{what} XML string>"
    else:
        try:
            path = Path(urdf).expanduser().resolve()
        except TypeError:
            raise URDFError(
                f"{what} must be a path to a URDF or xacro file or a URDF XML string, "
                f"received {type(urdf).__name__}"
            ) from None
        label = str(path)
        if not path.is_file():
            raise URDFError(f"{what}: file not found", label)
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise URDFError(f"file is {size} bytes, over the limit of {MAX_URDF_BYTES}", label)
        data = path.read_bytes()
    if len(data) > MAX_URDF_BYTES:
        raise URDFError(f"URDF is {len(data)} bytes, over the limit of {MAX_URDF_BYTES}", label)
    declared: frozenset[str] = frozenset()
    if _is_xacro(data, path, xacro_args):
        data, declared = expand_xacro(data, label, path=path, args=xacro_args,
                                      package_dirs=package_dirs)
        if len(data) > MAX_URDF_BYTES:
            raise URDFError(
                f"the expanded xacro is {len(data)} bytes, over the limit of {MAX_URDF_BYTES}",
                label,
            )
    return UrdfSource(_parse_urdf(data, label), label, path, declared)


def _parse_urdf(data: bytes, label: str) -> yourdfpy.Robot:
    _refuse_dtd(data, label)
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
        remove_blank_text=True,
    )
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise URDFError(f"malformed XML: {exc}", label) from None
    tree = root.getroottree()
    if tree.docinfo.internalDTD is not None:
        raise URDFError("DTDs and XML entities are not allowed in a URDF", label)
    if root.tag != "robot":
        raise URDFError(f"root element must be <robot>, found <{root.tag}>", label)
    n_elements = len(root.findall("link")) + len(root.findall("joint"))
    if n_elements > MAX_ELEMENTS:
        raise URDFError(f"{n_elements} links and joints, over the limit of {MAX_ELEMENTS}", label)
    try:
        parsed = yourdfpy.URDF.load(
            io.BytesIO(etree.tostring(root)),
            build_scene_graph=False, load_meshes=False,
            build_collision_scene_graph=False, load_collision_meshes=False,
            filename_handler=lambda fname: fname,
        )
    except (ValueError, TypeError, AttributeError, KeyError, IndexError) as exc:
        raise URDFError(f"cannot interpret the URDF: {exc}", label) from None
    validate_urdf(parsed.robot, label)
    return parsed.robot


def _finite(name: str, value: object, label: str, shape: Sequence[int] | None = None) -> None:
    arr = np.asarray(value, dtype=float)
    if shape is not None and arr.shape != tuple(shape):
        raise URDFError(f"{name} has shape {arr.shape}, expected {tuple(shape)}", label)
    if not np.all(np.isfinite(arr)):
        raise URDFError(f"{name} contains non-finite numbers: {arr.tolist()}", label)


def _check_inertial(link: yourdfpy.Link, label: str) -> None:
    inertial = link.inertial
    if inertial is None:
        return
    mass = 0.0 if inertial.mass is None else float(inertial.mass)
    if not math.isfinite(mass):
        raise URDFError(f"link {link.name!r}: mass is not finite ({mass})", label)
    if mass < 0.0:
        raise URDFError(f"link {link.name!r}: negative mass {mass} kg", label)
    if inertial.origin is not None:
        _finite(f"link {link.name!r} inertial origin", inertial.origin, label, (4, 4))
    if inertial.inertia is None:
        return
    inertia = np.asarray(inertial.inertia, dtype=float)
    _finite(f"link {link.name!r} inertia", inertia, label, (3, 3))
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    # Real URDFs carry rounding noise (TIAGo's antenna links: −3.5e-8 kg m²). Violations below
    # INERTIA_TOLERANCE (absolute) are accepted with a warning; larger ones are errors.
    a, b, c = eig
    worst = max(-a, c - a - b, 0.0)
    if worst > INERTIA_TOLERANCE:
        what = ("is not positive semi-definite" if a < 0 else
                "violates the triangle inequality (no rigid body has it)")
        raise URDFError(
            f"link {link.name!r}: inertia tensor {what}: principal moments "
            f"{[float(x) for x in eig]} kg m²",
            label,
        )
    if worst > 1e-12:
        warnings.warn(
            f"{label}: link {link.name!r}: inertia principal moments {eig.tolist()} violate "
            f"physical consistency by {worst:.2g} kg m² (below the {INERTIA_TOLERANCE} kg m² "
            "tolerance: accepted)",
            stacklevel=3,
        )


def _unique_names(kind: str, names: list[str], label: str) -> list[str]:
    if any(not name for name in names):
        raise URDFError(f"a <{kind}> has no name", label)
    dup = sorted(n for n, c in Counter(names).items() if c > 1)
    if dup:
        raise URDFError(f"duplicate {kind} names: {dup[:10]}", label)
    return names


def validate_urdf(robot: yourdfpy.Robot, label: str) -> None:
    """Check names, tree structure, joint data and inertias of a parsed URDF.

    Raises:
        URDFError: naming the offending link or joint.
    """
    if not robot.links:
        raise URDFError("the URDF has no <link>", label)
    link_names = _unique_names("link", [link.name for link in robot.links], label)
    _unique_names("joint", [j.name for j in robot.joints], label)
    links = set(link_names)
    parent_of: dict[str, str] = {}
    for j in robot.joints:
        if j.type not in _KNOWN_TYPES:
            raise URDFError(
                f"joint {j.name!r}: unknown type {j.type!r}; valid types are {list(_KNOWN_TYPES)}",
                label,
            )
        if j.type in ("floating", "planar"):
            raise URDFError(
                f"joint {j.name!r} is {j.type!r}: mmrbd adds the planar base pose (x, y, θ) "
                "itself; remove this joint and give the base model instead",
                label,
            )
        for role, name in (("parent", j.parent), ("child", j.child)):
            if name not in links:
                raise URDFError(f"joint {j.name!r}: {role} link {name!r} does not exist", label)
        if j.child in parent_of:
            raise URDFError(
                f"link {j.child!r} is the child of two joints ({parent_of[j.child]!r} and "
                f"{j.name!r}); a URDF must be a tree",
                label,
            )
        parent_of[j.child] = j.name
        if j.origin is not None:
            _finite(f"joint {j.name!r} origin", j.origin, label, (4, 4))
        if j.type in _MOVING:
            axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, float)
            _finite(f"joint {j.name!r} axis", axis, label, (3,))
            if np.linalg.norm(axis) < 1e-9:
                raise URDFError(f"joint {j.name!r}: axis has zero length", label)
        if j.type in ("revolute", "prismatic"):
            lim = j.limit
            if lim is None or lim.lower is None or lim.upper is None:
                raise URDFError(f"joint {j.name!r} ({j.type}) needs <limit lower upper>", label)
            if lim.effort is None or lim.velocity is None:
                raise URDFError(
                    f"joint {j.name!r} ({j.type}): <limit> needs effort and velocity attributes",
                    label,
                )
            if not (math.isfinite(lim.lower) and math.isfinite(lim.upper)):
                raise URDFError(f"joint {j.name!r}: limits must be finite", label)
            if lim.lower > lim.upper:
                raise URDFError(
                    f"joint {j.name!r}: lower limit {lim.lower} > upper limit {lim.upper}", label
                )
    roots = [n for n in link_names if n not in parent_of]
    if len(roots) != 1:
        raise URDFError(
            f"a URDF must have exactly one root link, found {len(roots)}: {roots[:10]} "
            "(a cycle of joints leaves none)",
            label,
        )
    # every link must be reachable from the root (rules out cycles detached from the root)
    children: dict[str, list[str]] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j.child)
    seen, stack = set(), [roots[0]]
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        stack.extend(children.get(n, ()))
    if seen != links:
        raise URDFError(f"links not connected to the root: {sorted(links - seen)[:10]}", label)
    for link in robot.links:
        _check_inertial(link, label)


def root_link(robot: yourdfpy.Robot) -> str:
    """Name of the (validated) tree's root link."""
    children = {j.child for j in robot.joints}
    return next(link.name for link in robot.links if link.name not in children)
