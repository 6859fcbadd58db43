"""Musculotendon parameter scaling: optimal fiber length and tendon slack length for a scaled model.

Three methods, each returning new :class:`~myoforce.data.MuscleParameters` and a
:class:`MTScalingReport`:

* :func:`scale_mt_parameters_linear` — OpenSim ScaleTool style: both lengths scaled by the ratio of
  musculotendon lengths between the scaled and the generic model at one pose.
* :func:`scale_mt_parameters_standing` — optimal fiber length from the longest rigid-tendon fiber
  length over a motion, with constant aponeurosis width (pennation angle follows).
* :func:`scale_mt_parameters_modenese` — operating-condition preserving scaling (Modenese et al.
  2016): keep the reference model's normalized fiber and tendon lengths over the range of motion,
  least squares for the two lengths.

Only ``optimal_fiber_length``, ``tendon_slack_length`` and (standing method) the pennation angle at
optimal fiber length change; every other parameter is copied. The exact procedures are written
out in docs/geometry.md.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from ..backends import import_opensim
from ..data import MuscleParameters, MusculotendonGeometry, TimeSeries
from ..errors import ChannelError, DataQualityWarning, ModelError
from ..muscle.pennation import fiber_length_and_cosine, fiber_width

__all__ = [
    "MTScalingReport",
    "scale_mt_parameters_linear",
    "scale_mt_parameters_standing",
    "scale_mt_parameters_modenese",
]


@dataclass(frozen=True, eq=False)
class MTScalingReport:
    """What a musculotendon-parameter scaling did, per muscle.

    Parameters
    ----------
    method : str
        ``"linear"``, ``"standing"`` or ``"modenese2016"``.
    names : tuple of str
        Muscles, in the order of the returned parameters.
    optimal_fiber_length_ratio : ndarray of shape (n_muscles,), 1
        New / old optimal fiber length.
    tendon_slack_length_ratio : ndarray of shape (n_muscles,), 1
        New / old tendon slack length.
    per_muscle : mapping of str to ndarray of shape (n_muscles,)
        Method-specific diagnostics, documented by each function.
    notes : tuple of str
        Settings and anything the caller should know (muscles out of range ...).
    """

    method: str
    names: tuple[str, ...]
    optimal_fiber_length_ratio: np.ndarray
    tendon_slack_length_ratio: np.ndarray
    per_muscle: Mapping[str, np.ndarray] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(self.names))
        for f in ("optimal_fiber_length_ratio", "tendon_slack_length_ratio"):
            arr = np.array(getattr(self, f), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, f, arr)
        frozen = {}
        for k, v in dict(self.per_muscle).items():
            arr = np.array(v)
            arr.setflags(write=False)
            frozen[k] = arr
        object.__setattr__(self, "per_muscle", MappingProxyType(frozen))
        object.__setattr__(self, "notes", tuple(self.notes))


# --------------------------------------------------------------------------- helpers
def _params_of(model, params: MuscleParameters | None) -> MuscleParameters:
    from .muscle_parameters import read_muscle_parameters

    p = read_muscle_parameters(model) if params is None else params
    if not isinstance(p, MuscleParameters):
        raise TypeError(f"params must be MuscleParameters, got {type(p).__name__}")
    return p


def _coordinate_grid(topo, k_idx, n_points, max_poses):
    """Full-factorial grid over the ranges of coordinates ``k_idx`` (other coordinates at default).

    ``min(n_points, floor(max_poses ** (1 / d)))`` points per coordinate (at least 2) for ``d``
    coordinates.
    """
    d = len(k_idx)
    n = max(2, min(n_points, int(np.floor(max_poses ** (1.0 / d) + 1e-9)) if d else 1))
    axes = [np.linspace(topo.range_min[k], topo.range_max[k], n) for k in k_idx]
    grid = np.array(list(itertools.product(*axes))) if d else np.zeros((1, 0))
    q = np.tile(topo.default_values, (grid.shape[0], 1))
    q[:, k_idx] = grid
    return q


# --------------------------------------------------------------------------- (a) linear
def scale_mt_parameters_linear(
    generic_model,
    scaled_model,
    generic_params: MuscleParameters | None = None,
    *,
    pose: Mapping[str, float] | None = None,
) -> tuple[MuscleParameters, MTScalingReport]:
    """Scale optimal fiber and tendon slack lengths with the musculotendon length (ScaleTool style).

    For every muscle, ``s = l_MT(scaled model, pose) / l_MT(generic model, pose)``;
    ``l_opt' = s * l_opt`` and ``l_ts' = s * l_ts``. Pennation angle, forces and the rest are
    copied. This is what OpenSim's ScaleTool does (``Muscle::postScale``): it evaluates both lengths
    in the state it scales in, i.e. at the generic model's default coordinate values (before
    marker placement changes the defaults).

    Parameters
    ----------
    generic_model, scaled_model : str, os.PathLike, opensim.Model or OsimModel
        Models with the same coordinate and muscle names.
    generic_params : MuscleParameters, optional
        The parameters to scale. Default: read from ``generic_model``.
    pose : mapping of str to float, optional
        Coordinate values (rad or m) of the pose; coordinates not given take the *generic* model's
        default values. Default: the generic model's default pose.

    Returns
    -------
    (MuscleParameters, MTScalingReport)
        ``per_muscle``: ``generic_length`` and ``scaled_length`` (m), ``scale_factor`` (1).

    References
    ----------
    .. [1] Delp SL, Anderson FC, Arnold AS et al. (2007). OpenSim: open-source software to create
       and analyze dynamic simulations of movement. IEEE Trans Biomed Eng 54:1940-1950.
    """
    from .geometry import LengthEvaluator

    import_opensim()
    p = _params_of(generic_model, generic_params)
    g_eval = LengthEvaluator(generic_model)
    cs = g_eval.model.getCoordinateSet()
    names = [cs.get(i).getName() for i in range(cs.getSize())]
    values = np.array([cs.get(i).getDefaultValue() for i in range(cs.getSize())])
    rotational = [cs.get(i).getMotionType() == 1 for i in range(cs.getSize())]
    for key, v in dict(pose or {}).items():
        if key not in names:
            raise ChannelError(f"pose names coordinate {key!r}, which the generic model lacks")
        values[names.index(key)] = float(v)
    ts = TimeSeries([0.0], values[None, :], names, ["rad" if r else "m" for r in rotational], name="pose")
    l_g = g_eval.lengths(ts, muscles=p.names).values[0]
    l_s = LengthEvaluator(scaled_model).lengths(ts, muscles=p.names).values[0]
    s = l_s / l_g
    new = p.replace(optimal_fiber_length=p.optimal_fiber_length * s, tendon_slack_length=p.tendon_slack_length * s)
    report = MTScalingReport(
        "linear", p.names, s, s,
        per_muscle={"generic_length": l_g, "scaled_length": l_s, "scale_factor": s},
        notes=("pose: generic model default coordinate values" + (" with overrides" if pose else ""),),
    )
    return new, report


# --------------------------------------------------------------------------- (b) standing / motion
def scale_mt_parameters_standing(
    params: MuscleParameters,
    lengths,
    *,
    max_normalized_fiber_length: float = 1.0,
    valid_range: tuple[float, float] = (0.5, 1.2),
) -> tuple[MuscleParameters, MTScalingReport]:
    """Optimal fiber length from the longest rigid-tendon fiber length over a motion.

    Procedure, for each muscle (tendon rigid at its slack length ``l_TS``, which is kept):

    1. aponeurosis width ``w = l_opt sin(alpha_0)`` from ``params`` (held constant);
    2. fiber length over the motion ``l_M(t) = (l_MT(t) - l_TS) / cos(alpha(t))`` with
       ``sin(alpha(t)) = w / l_M(t)``, i.e. ``l_M(t) = sqrt((l_MT(t) - l_TS)^2 + w^2)``;
    3. ``l_opt' = max_t l_M(t) / max_normalized_fiber_length`` (default: the longest fiber length
       over the motion becomes the optimal length, so the normalized fiber length peaks at 1);
    4. ``alpha_0' = asin(w / l_opt')`` so that the width stays ``w``.

    The normalized fiber length ``l_M(t) / l_opt'`` then lies in ``(0, max_normalized_fiber_length]``;
    muscles whose minimum is at or below ``valid_range[0]`` are listed in a DataQualityWarning and
    in the report (the motion stretches their fiber length by more than the ratio allows).

    Parameters
    ----------
    params : MuscleParameters
        Parameters to adapt (typically of the scaled model).
    lengths : MusculotendonGeometry or TimeSeries
        Musculotendon lengths (m) over the motion (a standing trial, a gait cycle), one channel per
        muscle of ``params`` (extra channels are ignored).
    max_normalized_fiber_length : float, default 1.0
        The normalized fiber length at the longest fiber of the motion; must lie in
        ``valid_range``.
    valid_range : (float, float), default (0.5, 1.2)
        The admissible normalized fiber lengths ``(low, high]``.

    Returns
    -------
    (MuscleParameters, MTScalingReport)
        ``per_muscle``: ``aponeurosis_width`` (m), ``max_fiber_length`` (m),
        ``min_normalized_fiber_length`` and ``max_normalized_fiber_length`` (1), ``in_range``
        (bool).

    Raises
    ------
    ChannelError
        ``lengths`` lacks a muscle of ``params``.
    ValueError
        ``l_MT <= l_TS`` somewhere (the rigid-tendon fiber would have no length along the line of
        action), or bad options.

    References
    ----------
    .. [1] Zajac FE (1989). Muscle and tendon: properties, models, scaling, and application to
       biomechanics and motor control. Crit Rev Biomed Eng 17:359-411 (constant-width pennation).
    """
    if not isinstance(params, MuscleParameters):
        raise TypeError(f"params must be MuscleParameters, got {type(params).__name__}")
    ts = lengths.lengths if isinstance(lengths, MusculotendonGeometry) else lengths
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"lengths must be a MusculotendonGeometry or TimeSeries, got {type(lengths).__name__}")
    low, high = (float(x) for x in valid_range)
    if not 0 <= low < high:
        raise ValueError(f"valid_range must be (low, high) with 0 <= low < high, got {valid_range}")
    peak = float(max_normalized_fiber_length)
    if not low < peak <= high:
        raise ValueError(f"max_normalized_fiber_length must be in ({low}, {high}], got {peak}")
    l_mt = ts.select(params.names).values  # ChannelError names a missing muscle
    if np.isnan(l_mt).any():
        raise ValueError("lengths contain NaN")
    l_ts = params.tendon_slack_length
    slack = l_mt <= l_ts
    if slack.any():
        bad = sorted({params.names[i] for i in np.flatnonzero(slack.any(axis=0))})
        raise ValueError(
            f"musculotendon length <= tendon slack length for {bad[:8]}{' ...' if len(bad) > 8 else ''}: "
            "the rigid-tendon fiber length is undefined there"
        )
    width = fiber_width(params.optimal_fiber_length, params.pennation_angle_at_optimal)
    l_m, _cos = fiber_length_and_cosine(l_mt - l_ts, width)
    l_opt = l_m.max(axis=0) / peak
    alpha0 = np.arcsin(np.clip(width / l_opt, 0.0, 1.0))
    norm = l_m / l_opt
    n_min, n_max = norm.min(axis=0), norm.max(axis=0)
    ok = (n_min > low) & (n_max <= high * (1 + 1e-12))
    notes = [f"max_normalized_fiber_length={peak}", f"valid_range=({low}, {high}]", f"{ts.n_frames} frames"]
    if not ok.all():
        bad = [params.names[i] for i in np.flatnonzero(~ok)]
        msg = f"normalized fiber length leaves ({low}, {high}] for {bad}"
        notes.append(msg)
        warnings.warn(msg, DataQualityWarning, stacklevel=2)
    new = params.replace(optimal_fiber_length=l_opt, pennation_angle_at_optimal=alpha0)
    report = MTScalingReport(
        "standing", params.names, l_opt / params.optimal_fiber_length, np.ones(params.n_muscles),
        per_muscle={"aponeurosis_width": width, "max_fiber_length": l_m.max(axis=0),
                    "min_normalized_fiber_length": n_min, "max_normalized_fiber_length": n_max, "in_range": ok},
        notes=tuple(notes),
    )
    return new, report


# --------------------------------------------------------------------------- (c) Modenese 2016
def modenese_least_squares(l_mt_reference, l_mt_target, optimal_fiber_length, tendon_slack_length,
                           pennation_angle_at_optimal):
    """Core of :func:`scale_mt_parameters_modenese` for one muscle (pure NumPy).

    Parameters
    ----------
    l_mt_reference, l_mt_target : ndarray of shape (n_poses,), m
        Musculotendon lengths of the reference and the target model at the same poses.
    optimal_fiber_length, tendon_slack_length : float, m
        Reference parameters.
    pennation_angle_at_optimal : float, rad

    Returns
    -------
    (float, float, dict)
        New optimal fiber length and tendon slack length (m), and diagnostics: ``n_poses`` used,
        ``rms_residual`` (m) of the linear system, ``normalized_fiber_length`` (reference, per
        used pose).

    Notes
    -----
    Reference operating conditions (rigid tendon at slack length, constant aponeurosis width
    ``w = l_opt sin(alpha_0)``): ``l_M = sqrt((l_MT - l_TS)^2 + w^2)``, ``lt_M = l_M / l_opt``,
    ``cos(alpha) = (l_MT - l_TS) / l_M``, ``lt_T = 1``. The target lengths must satisfy
    ``l_MT' = l_opt' lt_M cos(alpha) + l_TS' lt_T`` at every pose: a linear least-squares problem
    in ``(l_opt', l_TS')``, solved with non-negativity (scipy ``nnls``). Poses where the reference
    has ``l_MT <= l_TS`` (slack tendon) are left out.
    """
    from scipy.optimize import nnls

    l_ref = np.asarray(l_mt_reference, dtype=float)
    l_tgt = np.asarray(l_mt_target, dtype=float)
    keep = l_ref > tendon_slack_length
    if keep.sum() < 2:
        raise ValueError("fewer than 2 poses with a taut reference tendon: cannot fit 2 parameters")
    width = fiber_width(optimal_fiber_length, pennation_angle_at_optimal)
    l_m, cos_a = fiber_length_and_cosine(l_ref[keep] - tendon_slack_length, width)
    norm_fiber = l_m / optimal_fiber_length
    a = np.column_stack([norm_fiber * cos_a, np.ones(keep.sum())])
    x, _ = nnls(a, l_tgt[keep])
    resid = a @ x - l_tgt[keep]
    return float(x[0]), float(x[1]), {"n_poses": int(keep.sum()), "rms_residual": float(np.sqrt(np.mean(resid**2))),
                                      "normalized_fiber_length": norm_fiber}


def scale_mt_parameters_modenese(
    reference_model,
    target_model,
    reference_params: MuscleParameters | None = None,
    *,
    n_points: int = 11,
    max_poses: int = 625,
) -> tuple[MuscleParameters, MTScalingReport]:
    """Operating-condition-preserving scaling of optimal fiber and tendon slack lengths.

    For each muscle, the coordinates its path spans are sampled on a full-factorial grid over the
    *reference* model's coordinate ranges (up to ``n_points`` per coordinate, fewer when the grid
    would exceed ``max_poses``; locked coordinates and those the muscle does not span at their
    default values). The reference model's
    normalized fiber and tendon lengths at these poses are kept, and ``l_opt'`` and ``l_TS'`` of the
    target model are the least-squares solution of
    ``l_MT'(pose) = l_opt' lt_M(pose) cos(alpha(pose)) + l_TS' lt_T(pose)``
    (:func:`modenese_least_squares` gives the exact assumptions).

    Parameters
    ----------
    reference_model, target_model : str, os.PathLike, opensim.Model or OsimModel
        The reference (generic) model and the scaled or subject-specific one, with the same
        coordinate and muscle names.
    reference_params : MuscleParameters, optional
        Default: read from ``reference_model``.
    n_points : int, default 11
        Samples per spanned coordinate at most (11 for one or two coordinates).
    max_poses : int, default 625
        Upper bound of the grid size per muscle group: three coordinates get 8 points each, four
        get 5, five get 3.

    Returns
    -------
    (MuscleParameters, MTScalingReport)
        ``per_muscle``: ``n_poses`` (used), ``rms_residual`` (m), ``min_normalized_fiber_length``
        and ``max_normalized_fiber_length`` of the reference over the samples (1).

    References
    ----------
    .. [1] Modenese L, Ceseracciu E, Reggiani M, Lloyd DG (2016). Estimation of musculotendon
       parameters for scaled and subject specific musculoskeletal models using an optimization
       technique. J Biomech 49:141-148.
    """
    from ._geometry_topology import analyze_model
    from .geometry import LengthEvaluator
    from .muscle_parameters import model_muscles

    osim = import_opensim()
    if int(n_points) < 2:
        raise ValueError(f"n_points must be >= 2, got {n_points}")
    p = _params_of(reference_model, reference_params)
    ref_eval, tgt_eval = LengthEvaluator(reference_model), LengthEvaluator(target_model)
    ref, state, label = ref_eval.model, ref_eval.state, ref_eval.label
    by_name = {mu.getName(): mu for mu in model_muscles(ref)}
    absent = [n for n in p.names if n not in by_name]
    if absent:
        raise ChannelError(f"{label}: muscles {absent} of the parameters are not in the reference model")
    topo = analyze_model(osim, ref, state, [by_name[n] for n in p.names])
    free = ~topo.locked & ~topo.dependent
    names = topo.coordinate_names
    units = ["rad" if r else "m" for r in topo.rotational]
    groups: dict[tuple[int, ...], list[int]] = {}
    for i in range(p.n_muscles):
        groups.setdefault(tuple(np.flatnonzero(topo.spans[i] & free)), []).append(i)
    l_opt = p.optimal_fiber_length.copy()
    l_ts = p.tendon_slack_length.copy()
    diag = {k: np.full(p.n_muscles, np.nan) for k in ("n_poses", "rms_residual", "min_normalized_fiber_length",
                                                       "max_normalized_fiber_length")}
    cs = tgt_eval.model.getCoordinateSet()
    tgt_coordinates = {cs.get(i).getName() for i in range(cs.getSize())}
    for k_idx, members in groups.items():
        if not k_idx:
            raise ModelError(f"{label}: muscles {[p.names[i] for i in members]} span no free coordinate")
        q = _coordinate_grid(topo, list(k_idx), int(n_points), int(max_poses))
        ts = TimeSeries(np.arange(q.shape[0], dtype=float), q, names, units, name="range-of-motion grid")
        muscle_names = [p.names[i] for i in members]
        l_ref = ref_eval.lengths(ts, muscles=muscle_names).values
        # a target without some of the reference's coordinates (an armless subject model of a
        # full-body generic one) is fine as long as it has every coordinate these muscles span
        absent = [names[k] for k in k_idx if names[k] not in tgt_coordinates]
        if absent:
            raise ModelError(f"{tgt_eval.label}: lacks coordinates {absent} spanned by muscles {muscle_names}")
        l_tgt = tgt_eval.lengths(ts.select([n for n in names if n in tgt_coordinates]), muscles=muscle_names).values
        for j, i in enumerate(members):
            lo, lt, d = modenese_least_squares(l_ref[:, j], l_tgt[:, j], p.optimal_fiber_length[i],
                                               p.tendon_slack_length[i], p.pennation_angle_at_optimal[i])
            if lo <= 0:
                raise ModelError(f"muscle {p.names[i]!r}: the least-squares optimal fiber length is {lo} (<= 0)")
            l_opt[i], l_ts[i] = lo, lt
            diag["n_poses"][i] = d["n_poses"]
            diag["rms_residual"][i] = d["rms_residual"]
            diag["min_normalized_fiber_length"][i] = d["normalized_fiber_length"].min()
            diag["max_normalized_fiber_length"][i] = d["normalized_fiber_length"].max()
    new = p.replace(optimal_fiber_length=l_opt, tendon_slack_length=l_ts)
    report = MTScalingReport(
        "modenese2016", p.names, l_opt / p.optimal_fiber_length, l_ts / p.tendon_slack_length,
        per_muscle=diag,
        notes=(f"n_points={n_points}, max_poses={max_poses}", "rigid tendon at slack length in the reference",
               f"{len(groups)} groups of muscles spanning the same coordinates"),
    )
    return new, report
