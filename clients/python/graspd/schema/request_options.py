"""Every option of a DetectGraspsRequest in one table, so that ``graspd detect``'s flags, the
HTTP API's query parameters and the request fields cannot drift apart.

Each Option names the request field it sets (``params.num_samples``, ``hand.depth_m``,
``region.box``, ...), its value's kind, its help and the API's default (what the server uses
when the field is unset). From the table:

- add_request_arguments(parser): kebab-case flags (``--num-samples``, ``--hand-depth-m``,
  ``--region-box``), each defaulting to unset so that the server's default applies;
- apply_arguments(request, args): the parsed flags onto a DetectGraspsRequest;
- apply_query(request, params): string query parameters (the snake_case names) onto a
  request, raising InvalidArgumentError naming the parameter.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError
from graspd.v1 import detection_pb2, geometry_pb2

__all__ = [
    "OPTIONS",
    "REPRESENTATIONS",
    "Option",
    "add_request_arguments",
    "apply_arguments",
    "apply_query",
    "mask_from_bytes",
    "option",
    "parse_floats",
    "read_mask",
    "set_option",
]

REPRESENTATIONS = {
    "15": detection_pb2.IMAGE_REPRESENTATION_CHANNELS_15,
    "12": detection_pb2.IMAGE_REPRESENTATION_CHANNELS_12,
    "3": detection_pb2.IMAGE_REPRESENTATION_CHANNELS_3,
    "kappler": detection_pb2.IMAGE_REPRESENTATION_KAPPLER,
}
KINDS = ("int", "float", "bool", "box", "indices", "points", "representation", "mask", "str")
_TRUE = {"1", "true", "yes", "on", ""}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class Option:
    """One request option. ``name``: the query parameter and the flag (kebab-cased), also the
    argparse dest. ``target``: the request field, dotted from DetectGraspsRequest. ``kind``: one
    of KINDS. ``default``: the API's default, for the help (None: unset means none)."""

    name: str
    target: str
    kind: str
    help: str
    default: object = None
    aliases: tuple[str, ...] = ()  # extra CLI flags (the ones graspd detect always had)
    group: str = "detection"

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def flags(self) -> tuple[str, ...]:
        return (self.flag, *self.aliases)


def _p(name: str, kind: str, help: str, default: object = None, **kw) -> Option:
    return Option(name, f"params.{name}", kind, help, default, **kw)


def _hand(field: str, help: str, default: float) -> Option:
    return Option(f"hand_{field}", f"hand.{field}", "float", help, default, group="hand")


OPTIONS: tuple[Option, ...] = (
    _p("num_samples", "int", "samples drawn from the region", 500),
    _p("num_orientations", "int", "hand orientations about the curvature axis", 8),
    _p(
        "representation",
        "representation",
        "the grasp image and network: 15, 12, 3 channels or kappler",
        "15",
        aliases=("--channels",),
    ),
    _p("min_score", "float", "drop grasps scoring below this probability", 0.0),
    _p("max_grasps", "int", "return at most this many grasps (0: all)", 0),
    _p(
        "cluster_grasps",
        "bool",
        "keep only grasps with cluster_min_inliers similar ones (GPD's clustering)",
        False,
        aliases=("--cluster",),
    ),
    _p("cluster_min_inliers", "int", "similar grasps a clustered grasp needs", 1),
    _p("seed", "int", "seed of the random sampling: the same request gives the same grasps", 0),
    _p(
        "workspace",
        "box",
        "crop the cloud to this box (metres) before anything else",
    ),
    _p("voxel_size_m", "float", "voxel size of the preprocessing, in [0.0005, 0.05] m", 0.003),
    _p(
        "check_behind_hand",
        "bool",
        "drop a hand orientation with cloud points behind its base, where the wrist would be",
        True,
    ),
    _p("min_aperture_m", "float", "keep grasps at least this wide (m)", 0.0),
    _p("max_aperture_m", "float", "keep grasps at most this wide (m)", 0.085),
    _p(
        "sample_above_plane_m",
        "float",
        "sample only points more than this far (m) above the plane holding most of the cloud "
        "(a table); the hand search still sees the whole cloud",
    ),
    _p(
        "mirror_average",
        "bool",
        "score each candidate as the mean over its image and its three mirror images "
        "(4x the classify stage)",
        False,
    ),
    _p(
        "tabletop",
        "bool",
        "find the support plane and sample only on the clusters standing on it; the response "
        "reports the plane and the clusters",
        False,
    ),
    _hand("finger_width_m", "finger width (m)", 0.01),
    _hand("outer_diameter_m", "distance between the open fingers' outer faces (m)", 0.12),
    _hand("depth_m", "finger length along the approach (m)", 0.06),
    _hand("height_m", "finger extent along the hand axis (m)", 0.02),
    _hand("init_bite_m", "how far the fingers reach past the first contact (m)", 0.01),
    Option(
        "region_indices",
        "region.point_indices",
        "indices",
        "sample only the voxels holding these point indices (comma-separated, or @FILE)",
        group="region",
    ),
    Option(
        "region_sample_points",
        "region.sample_points",
        "points",
        "use these positions as the samples (x,y,z; several separated by ';')",
        group="region",
    ),
    Option(
        "region_box",
        "region.box",
        "box",
        "sample only the preprocessed points inside this box (metres)",
        group="region",
    ),
    Option(
        "mask",
        "region.mask.mask",
        "mask",
        "sample only under the nonzero pixels of this mask (PNG or NPY), the size of the depth "
        "image or organized cloud it is laid over",
        group="region",
    ),
    Option(
        "mask_depth_image_index",
        "region.mask.depth_image_index",
        "int",
        "the depth image the mask applies to (unset: the organized cloud, or the only depth image)",
        group="region",
    ),
    Option(
        "frame_id",
        "frame_id",
        "str",
        "the grasps' frame when the request has no cloud",
        group="request",
    ),
)
_BY_NAME = {o.name: o for o in OPTIONS}
REGION_OPTIONS = tuple(
    o.name for o in OPTIONS if o.target.startswith("region.") and o.kind != "int"
)


def option(name: str) -> Option:
    return _BY_NAME[name]


# --- values -------------------------------------------------------------------------------


def parse_floats(text: str, count: int | None, label: str) -> list[float]:
    """Finite numbers separated by commas or spaces (``count`` of them when given)."""
    parts = [t for t in text.replace(",", " ").split() if t]
    try:
        values = [float(t) for t in parts]
    except ValueError:
        raise InvalidArgumentError(label, f"expected numbers, got {text!r}") from None
    if count is not None and len(values) != count:
        raise InvalidArgumentError(label, f"expected {count} numbers, got {len(values)}")
    if not all(np.isfinite(values)):
        raise InvalidArgumentError(label, "holds NaN or infinite values")
    return values


def _indices(text: str, label: str) -> list[int]:
    if text.startswith("@"):
        path = Path(text[1:])
        if not path.is_file():
            raise InvalidArgumentError(label, f"no such file: {path}")
        text = path.read_text()
    parts = [t for t in text.replace(",", " ").split() if t]
    try:
        values = [int(t) for t in parts]
    except ValueError:
        raise InvalidArgumentError(label, f"expected integers, got {text[:80]!r}") from None
    if not values:
        raise InvalidArgumentError(label, "is empty")
    if min(values) < 0:
        raise InvalidArgumentError(label, "holds negative indices")
    return values


def _parse(opt: Option, text: str, label: str) -> object:
    """A query parameter's string as the option's value."""
    text = text.strip()
    kind = opt.kind
    try:
        if kind == "int":
            return int(text)
        if kind == "float":
            return float(text)
        if kind == "str":
            return text
    except ValueError:
        noun = "an integer" if kind == "int" else "a number"
        raise InvalidArgumentError(label, f"must be {noun}, got {text!r}") from None
    if kind == "bool":
        if text.lower() in _TRUE:
            return True
        if text.lower() in _FALSE:
            return False
        raise InvalidArgumentError(label, f"must be true or false, got {text!r}")
    if kind == "box":
        return parse_floats(text, 6, label)
    if kind == "indices":
        if text.startswith("@"):
            raise InvalidArgumentError(label, "@FILE is for the command line; list the indices")
        return _indices(text, label)
    if kind == "points":
        rows = [r for r in text.split(";") if r.strip()]
        if not rows:
            raise InvalidArgumentError(label, "is empty")
        return [parse_floats(r, 3, label) for r in rows]
    if kind == "representation":
        return text
    raise InvalidArgumentError(
        label, "cannot be a query parameter: send the mask as a multipart part named 'mask'"
    )


def _box(values: Sequence[float], label: str) -> geometry_pb2.Box:
    v = [float(x) for x in values]
    if len(v) != 6:
        raise InvalidArgumentError(
            label, f"expected 6 numbers (min x y z, max x y z), got {len(v)}"
        )
    lo, hi = v[:3], v[3:]
    if any(a > b for a, b in zip(lo, hi, strict=True)):
        raise InvalidArgumentError(label, f"min corner {lo} exceeds max corner {hi}")
    return geometry_pb2.Box(min_corner_m=wire.vector3(lo), max_corner_m=wire.vector3(hi))


def read_mask(path: str | Path, label: str = "mask") -> np.ndarray | bytes:
    """A mask file as build_detect_request takes it (mask_from_bytes)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidArgumentError(label, f"no such file: {p}")
    return mask_from_bytes(p.read_bytes(), label, str(p))


def mask_from_bytes(data: bytes, label: str = "mask", name: str = "") -> np.ndarray | bytes:
    """A mask file's bytes as build_detect_request takes them: a PNG's bytes as they are (the
    server decodes them) or an NPY's (H, W) array, nonzero where the target is."""
    if data.startswith(wire.PNG_SIGNATURE):
        return data
    if data.startswith(b"\x93NUMPY"):
        from graspd.schema.cloud_files import load_npy

        a = load_npy(data, label)
        if a.ndim != 2:
            raise InvalidArgumentError(label, f"must be an (H, W) array, got shape {a.shape}")
        return a != 0
    raise InvalidArgumentError(label, f"{name or 'the file'}: a mask is a PNG or an NPY file")


def set_option(
    req: detection_pb2.DetectGraspsRequest, opt: Option, value: object, label: str | None = None
) -> None:
    """Set one option's (typed) value on the request; errors name ``label`` (default: the
    option's name)."""
    label = label or opt.name
    if opt.kind == "representation":
        key = str(value)
        if key not in REPRESENTATIONS:
            raise InvalidArgumentError(
                label, f"must be one of {', '.join(REPRESENTATIONS)}, got {key!r}"
            )
        req.params.representation = REPRESENTATIONS[key]
        return
    if opt.kind == "box":
        box = _box(value, label)  # type: ignore[arg-type]
        parent, leaf = _resolve(req, opt.target)
        getattr(parent, leaf).CopyFrom(box)
        return
    if opt.kind == "indices":
        values = list(value)  # type: ignore[call-overload]
        if not values or min(values) < 0:
            raise InvalidArgumentError(label, "must be a non-empty list of indices >= 0")
        del req.region.point_indices.indices[:]
        req.region.point_indices.indices.extend(int(i) for i in values)
        return
    if opt.kind == "points":
        pts = np.asarray(value, dtype=np.float64).reshape(-1, 3)
        del req.region.sample_points.points[:]
        req.region.sample_points.points.extend(wire.vector3(p) for p in pts)
        return
    if opt.kind == "mask":
        req.region.mask.mask.CopyFrom(wire.encode_image(value, label))  # type: ignore[arg-type]
        return
    parent, leaf = _resolve(req, opt.target)
    if opt.kind == "int":
        try:
            number = int(value)  # type: ignore[call-overload]
        except (ValueError, TypeError):
            number = -1
        if number < 0 or (number != value and not isinstance(value, str)):
            raise InvalidArgumentError(label, f"must be an integer >= 0, got {value!r}")
        try:
            setattr(parent, leaf, number)
        except ValueError:  # past the field's range
            raise InvalidArgumentError(label, f"is out of range: {value!r}") from None
    elif opt.kind == "float":
        v = float(value)  # type: ignore[arg-type]
        if not np.isfinite(v):
            raise InvalidArgumentError(label, f"must be finite, got {value!r}")
        setattr(parent, leaf, v)
    elif opt.kind == "bool":
        setattr(parent, leaf, bool(value))
    else:
        setattr(parent, leaf, str(value))


def _resolve(req, target: str):
    *path, leaf = target.split(".")
    msg = req
    for part in path:
        msg = getattr(msg, part)
    return msg, leaf


def _check_one_region(names: Iterable[str], label_of) -> None:
    given = sorted((n for n in names if n in REGION_OPTIONS), key=REGION_OPTIONS.index)
    if len(given) > 1:
        a, b = given[:2]
        raise InvalidArgumentError(label_of(b), f"give one region ({label_of(a)} is given already)")


# --- argparse -----------------------------------------------------------------------------


def _default_text(opt: Option) -> str:
    if opt.default is None:
        return ""
    d = opt.default
    if isinstance(d, bool):
        d = str(d).lower()
    return f" (default: {d})"


def add_request_arguments(
    parser: argparse.ArgumentParser, skip: Iterable[str] = (), groups: bool = True
) -> None:
    """Add a flag per option (kebab case, each defaulting to unset: the API's default applies).
    ``skip``: option names the caller handles itself."""
    skip = set(skip)
    sections: dict[str, argparse._ArgumentGroup | argparse.ArgumentParser] = {}
    titles = {
        "detection": "detection options (the request's params)",
        "hand": "hand geometry",
        "region": "where to sample (one of)",
        "request": "request",
    }
    for opt in OPTIONS:
        if opt.name in skip:
            continue
        if opt.group not in sections:
            sections[opt.group] = parser.add_argument_group(titles[opt.group]) if groups else parser
        p = sections[opt.group]
        helptext = opt.help + _default_text(opt)
        kw: dict = {"dest": opt.name, "default": None, "help": helptext}
        if opt.kind == "int":
            p.add_argument(*opt.flags, type=int, metavar="N", **kw)
        elif opt.kind == "float":
            p.add_argument(*opt.flags, type=float, metavar="X", **kw)
        elif opt.kind == "str":
            p.add_argument(*opt.flags, **kw)
        elif opt.kind == "bool":
            p.add_argument(*opt.flags, action=argparse.BooleanOptionalAction, **kw)
        elif opt.kind == "box":
            p.add_argument(
                *opt.flags,
                type=float,
                nargs=6,
                metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                **kw,
            )
        elif opt.kind == "indices":
            p.add_argument(*opt.flags, metavar="I,J,...|@FILE", **kw)
        elif opt.kind == "points":
            p.add_argument(
                *opt.flags, type=float, nargs=3, action="append", metavar=("X", "Y", "Z"), **kw
            )
        elif opt.kind == "representation":
            p.add_argument(*opt.flags, choices=tuple(REPRESENTATIONS), **kw)
        elif opt.kind == "mask":
            p.add_argument(*opt.flags, metavar="MASK.png|.npy", **kw)


def apply_arguments(
    req: detection_pb2.DetectGraspsRequest, args: argparse.Namespace, skip: Iterable[str] = ()
) -> detection_pb2.DetectGraspsRequest:
    """Set every option given on the command line (not None in ``args``); errors name the
    flag."""
    skip = set(skip)
    given = {
        o.name: getattr(args, o.name)
        for o in OPTIONS
        if o.name not in skip and getattr(args, o.name, None) is not None
    }
    _check_one_region(given, lambda n: option(n).flag)
    for name, value in given.items():
        opt = option(name)
        label = opt.flag
        if opt.kind == "indices":
            value = _indices(str(value), label)
        elif opt.kind == "mask":
            value = read_mask(value, label)
        set_option(req, opt, value, label)
    return req


def apply_query(
    req: detection_pb2.DetectGraspsRequest,
    params: Mapping[str, str | Sequence[str]],
    ignore: Iterable[str] = (),
) -> detection_pb2.DetectGraspsRequest:
    """Set the options given as query parameters (snake_case names, string values; a list
    takes its last value, except region_sample_points which joins them). A parameter the table
    does not know, or a bad value, is an InvalidArgumentError naming the parameter. ``ignore``:
    parameters the caller reads itself."""
    ignore = set(ignore)
    known = {}
    for name, raw in params.items():
        if name in ignore:
            continue
        if name not in _BY_NAME:
            raise InvalidArgumentError(
                name, "is not a detect option (see the API's query parameters)"
            )
        known[name] = raw
    _check_one_region(known, lambda n: n)
    for name, raw in known.items():
        opt = _BY_NAME[name]
        values = [raw] if isinstance(raw, str) else list(raw)
        text = ";".join(values) if opt.kind == "points" else values[-1]
        set_option(req, opt, _parse(opt, text, name), name)
    return req
