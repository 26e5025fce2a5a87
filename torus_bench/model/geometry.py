"""The arms' planar geometry, read from the pair's MJCF (robots/mjcf/pair/pair.xml): link
lengths, shoulder positions and the bar's length, so kinematics and the models cannot drift
apart. Read with the standard XML parser (no MuJoCo import), once, at first use.

Where each number lives in the MJCF: shoulder x = `<arm>_K` body pos; K = `<arm>_L` body pos
(elbow along link K); L = `<arm>_wrist` site pos (wrist along link L); bar length = the
`bar_right_end` site's x in the bar body (its left end is the left wrist point).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from torus_bench.errors import ModelError
from torus_bench.resources import mjcf_dir

ARM_NAMES: tuple[str, ...] = ("left", "right")


@dataclass(frozen=True)
class ArmGeometry:
    link_k: float  # [m] shoulder to elbow
    link_l: float  # [m] elbow to wrist
    bar_length: float  # [m] wrist point to wrist point
    base_x: Mapping[str, float]  # [m] shoulder x per arm (z = 0)


def _xyz(element: ET.Element, what: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in element.get("pos", "0 0 0").split())
    except ValueError:
        raise ModelError(f"{what}: pos must be three numbers, got {element.get('pos')!r}") from None
    return x, y, z


def _find(root: ET.Element, tag: str, name: str, file: str) -> ET.Element:
    found = root.find(f".//{tag}[@name='{name}']")
    if found is None:
        raise ModelError(f"{file}: no <{tag} name={name!r}> (needed for the arm geometry)")
    return found


@functools.cache
def arm_geometry() -> ArmGeometry:
    """The geometry of both arms and the bar from the pair's MJCF; checks that both arms have
    the same links and that every offset lies along the link's x axis (a planar chain)."""
    file = mjcf_dir() / "pair" / "pair.xml"
    try:
        root = ET.parse(file).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read {file}: {exc}") from None
    where = str(file)
    base_x, links = {}, {}
    for arm in ARM_NAMES:
        bx, by, bz = _xyz(_find(root, "body", f"{arm}_K", where), f"{arm}_K")
        k = _xyz(_find(root, "body", f"{arm}_L", where), f"{arm}_L")
        w = _xyz(_find(root, "site", f"{arm}_wrist", where), f"{arm}_wrist")
        if by or bz or k[1] or k[2] or w[1] or w[2]:
            raise ModelError(f"{where}: {arm} arm is not a planar chain along its links' x axes")
        base_x[arm], links[arm] = bx, (k[0], w[0])
    if links["left"] != links["right"]:
        raise ModelError(f"{where}: the arms differ (K, L) = {links['left']} vs {links['right']}; "
                         "the kinematics assume two equal arms")
    end = _xyz(_find(root, "site", "bar_right_end", where), "bar_right_end")
    link_k, link_l = links["left"]
    return ArmGeometry(link_k, link_l, end[0], MappingProxyType(base_x))
