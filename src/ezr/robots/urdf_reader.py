"""A URDF read so that MuJoCo compiles whatever it holds, and the folder of the packaged URDFs.

:func:`urdf_spec` resolves package and relative mesh paths, converts the meshes MuJoCo
cannot decode, gives the root link a floating joint and moving links without mass the
least MuJoCo integrates, and balances invalid inertias; :mod:`ezr.robots.assembly` then
adds the porting conventions' parts.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

from ezr.errors import ConfigError

if TYPE_CHECKING:
    import mujoco

__all__ = ["example_robot_data", "mesh_cache", "urdf_spec"]

#: Mesh formats MuJoCo decodes; any other is converted to STL (:func:`mesh_cache`).
_DECODED = {".stl", ".obj", ".msh"}
#: The mass [kg] and principal inertia [kg·m²] a moving link without them gets (Romeo's
#: finger links): a gram on a 1 cm scale; MuJoCo cannot integrate a massless body.
MIN_MASS_KG = 1e-3
MIN_INERTIA_KGM2 = 1e-7


def example_robot_data() -> Path:
    """The folder of the ``example-robot-data`` package's robots.

    Raises:
        ConfigError: the package is not installed; the message says how to install it.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ConfigError(
            "the real robots need the example-robot-data package: pip install 'ezr[robots]' "
            "(make test installs it)"
        ) from None
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    if not (root / "robots").is_dir():
        raise ConfigError(f"example-robot-data is installed but {root}/robots is missing")
    return root


def mesh_cache() -> Path:
    """The folder of converted meshes: ``$XDG_CACHE_HOME/ezr/meshes`` (``~/.cache``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ezr" / "meshes"


def _decodable(mesh: Path) -> Path:
    """``mesh`` itself if MuJoCo decodes its format, else its STL conversion (cached).

    The conversion is trimesh's (COLLADA through pycollada), cached under
    :func:`mesh_cache` by the file's content hash, so that it runs once per mesh.
    """
    if mesh.suffix.lower() in _DECODED:
        return mesh
    if not mesh.is_file():
        raise ConfigError(f"mesh {mesh} is missing (named in the URDF)")
    digest = hashlib.sha256(mesh.read_bytes()).hexdigest()[:20]
    out = mesh_cache() / f"{mesh.stem}-{digest}.stl"
    if out.is_file():
        return out
    try:
        import trimesh
    except ImportError:
        raise ConfigError(
            f"mesh {mesh.name}: MuJoCo cannot read {mesh.suffix} meshes and converting them "
            "needs trimesh: pip install 'ezr[robots]'"
        ) from None
    from ezr.io import write_atomic

    try:
        converted = trimesh.load(str(mesh), force="mesh")
    except Exception as exc:  # trimesh raises whatever its format readers raise
        raise ConfigError(f"mesh {mesh}: trimesh cannot read it ({exc})") from None
    out.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(out, lambda tmp: converted.export(str(tmp), file_type="stl"))


def _resolve(filename: str, urdf: Path, packages: Mapping[str, Path]) -> Path:
    """A URDF mesh's file: ``package://NAME/…`` in ``packages``, else beside the URDF."""
    if filename.startswith("package://"):
        name, _, rest = filename.removeprefix("package://").partition("/")
        if name not in packages:
            known = ", ".join(sorted(packages)) or "none"
            raise ConfigError(
                f"mesh {filename!r}: package {name!r} is not known (known: {known}); "
                "name its folder in UrdfPort(packages={...})"
            )
        return Path(packages[name]) / rest
    path = Path(filename.removeprefix("file://"))
    return path if path.is_absolute() else urdf.parent / path


def _floating_base(root: ET.Element) -> str:
    """The URDF's root link, given a floating joint ``root`` from a new world link.

    MuJoCo fuses a URDF's jointless root link into the world; the floating joint makes
    it the free-floating pelvis. A root already on a floating joint is kept.
    """
    joints = root.findall("joint")  # the robot's own (a transmission names joints too)
    children = {str(child.get("link")) for j in joints if (child := j.find("child")) is not None}
    links = [str(link.get("name")) for link in root.findall("link")]
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ConfigError(f"the URDF must have one root link, it has {len(roots)}: {roots}")
    floating = [j for j in joints if j.get("type") == "floating"]
    if floating:
        return roots[0]
    world = ET.Element("link", name="ezr_world")
    joint = ET.Element("joint", name="root", type="floating")
    ET.SubElement(joint, "parent", link="ezr_world")
    ET.SubElement(joint, "child", link=roots[0])
    root.insert(0, joint)
    root.insert(0, world)
    return roots[0]


def _bound_masses(root: ET.Element) -> None:
    """Give each moving link without mass or inertia the least ones MuJoCo integrates.

    :data:`MIN_MASS_KG` and :data:`MIN_INERTIA_KGM2`; a fixed link, fused into its
    parent, keeps its none.
    """
    moving = {
        str(child.get("link"))
        for j in root.findall("joint")
        if j.get("type") != "fixed" and (child := j.find("child")) is not None
    }
    for link in root.findall("link"):
        if link.get("name") not in moving:
            continue
        inertial = link.find("inertial")
        if inertial is None:
            inertial = ET.SubElement(link, "inertial")
        mass = inertial.find("mass")
        if mass is None:
            mass = ET.SubElement(inertial, "mass")
        if float(mass.get("value", 0.0)) <= 0.0:
            mass.set("value", str(MIN_MASS_KG))
        inertia = inertial.find("inertia")
        if inertia is None:
            inertia = ET.SubElement(inertial, "inertia")
        diagonal = ("ixx", "iyy", "izz")
        if all(float(inertia.get(k, 0.0)) <= 0.0 for k in diagonal):
            inertia.attrib.update({k: str(MIN_INERTIA_KGM2) for k in diagonal})


def urdf_spec(urdf: Path, packages: Mapping[str, Path]) -> tuple[mujoco.MjSpec, str]:
    """A URDF as an ``MjSpec`` that compiles, and the name of its base (root link) body.

    Mesh paths are resolved (:func:`_resolve`) and meshes of formats MuJoCo cannot
    decode converted (:func:`_decodable`); the visual meshes are kept (drawn, never
    colliding); the root link gets a floating joint (:func:`_floating_base`); an inertia
    that breaks the triangle inequality (``A + B ≥ C``) is balanced by MuJoCo's
    ``balanceinertia`` rule (its three diagonal elements set to their mean), and a
    moving link without mass or inertia gets :data:`MIN_MASS_KG` and
    :data:`MIN_INERTIA_KGM2` (:func:`_bound_masses`).
    """
    import mujoco

    try:
        root = ET.fromstring(urdf.read_text(encoding="utf-8"))
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"urdf {urdf}: cannot read it ({exc})") from None
    for mesh in root.iter("mesh"):
        mesh.set("filename", str(_decodable(_resolve(str(mesh.get("filename")), urdf, packages))))
    base = _floating_base(root)
    _bound_masses(root)
    extension = ET.Element("mujoco")  # MuJoCo's own element in a URDF: compiler flags
    ET.SubElement(extension, "compiler", discardvisual="false", balanceinertia="true")
    root.insert(0, extension)
    try:
        spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as exc:  # MuJoCo's URDF parser names the element
        raise ConfigError(f"urdf {urdf}: MuJoCo cannot read it: {exc}") from None
    return spec, base
