"""Readers for published in-vivo reference loads used to validate contact forces.

* :func:`read_etibia` — the instrumented-knee (eTibia) tibiofemoral forces of the Knee Grand
  Challenge, as MATLAB ``eTibia_data.mat`` (Modenese et al. 2021 repository layout).
* :func:`read_orthoload_force` / :func:`read_orthoload_forces` — OrthoLoad "Hip Joint III"
  peak-phase mean hip contact force vectors (Bergmann et al. 2016), as the small XML files of the
  HipJointForceModel repository.

Readers only read: no resampling, no reordering (the trial order of the ``.mat`` is kept as
stored), no unit conversion other than what the file states.

References
----------
.. [1] Fregly BJ, Besier TF, Lloyd DG, et al. (2012). Grand challenge competition to predict in
   vivo knee loads. J Orthop Res 30(4):503-513. doi:10.1002/jor.22023
.. [2] Modenese L, Barzan M, Carty CP (2021). Dependency of lower limb joint reaction forces on
   femoral version. Gait Posture 88:318-321. doi:10.1016/j.gaitpost.2021.06.014
.. [3] Bergmann G, Bender A, Dymke J, Duda G, Damm P (2016). Standardized loads acting in hip
   implants. PLoS ONE 11(5):e0155612. doi:10.1371/journal.pone.0155612
.. [4] Fischer MCM, et al. (2021). Effect of the underlying cadaver data and patient-specific
   adaptation of the femur and pelvis on the prediction of the hip joint force estimated using
   static models. J Biomech 119:110526. doi:10.1016/j.jbiomech.2021.110526
.. [5] Kutzner I, Heinlein B, Graichen F, Bender A, Rohlmann A, Halder A, Beier A, Bergmann G (2010).
   Loading of the knee joint during activities of daily living measured in vivo in five subjects.
   J Biomech 43(11):2164-2173. doi:10.1016/j.jbiomech.2010.03.046
.. [6] D'Lima DD, Fregly BJ, Colwell CW Jr (2013). Implantable sensor technology: measuring bone
   and joint biomechanics of daily life in vivo. Arthritis Res Ther 15(1):203. doi:10.1186/ar4138

* :data:`IN_VIVO_WALKING_PEAKS` / :func:`in_vivo_band` — the published in-vivo ranges of the peak
  resultant hip and knee contact force in level walking (%BW) that the report draws and the
  plausibility flags use.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data.timeseries import TimeSeries
from ..errors import ChannelError, InputFileError

__all__ = ["ETibiaData", "read_etibia", "OrthoLoadForce", "read_orthoload_force", "read_orthoload_forces",
           "InVivoBand", "IN_VIVO_WALKING_PEAKS", "in_vivo_band", "joint_kind", "orthoload_walking_range"]

_ETIBIA_COLUMNS = ("F_medial", "F_lateral", "F_total_magnitude")


@dataclass(frozen=True)
class ETibiaData:
    """Measured tibiofemoral contact forces of one subject and activity, time-normalised.

    Parameters
    ----------
    trial_names : tuple of str
        Trial names as stored (``.c3d`` suffix removed), in the file's order.
    labels : tuple of str
        Column names as stored (``F_medial``, ``F_lateral``, ``F_total_magnitude``).
    data : ndarray of shape (n_trials, n_samples, n_columns), N
        Force per trial, sample (0 … 100 % of the cycle, evenly spaced) and column.
    source : str
        The file and the struct path read.
    """

    trial_names: tuple[str, ...]
    labels: tuple[str, ...]
    data: np.ndarray
    source: str

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[1])

    @property
    def percent_cycle(self) -> np.ndarray:
        """ndarray of shape (n_samples,), % of the gait cycle (0 … 100)."""
        return np.linspace(0.0, 100.0, self.n_samples)

    def index(self, trial: str) -> int:
        """Position of ``trial`` (name with or without ``.c3d``, or its suffix such as ``ss11``)."""
        name = trial[:-4] if trial.lower().endswith(".c3d") else trial
        exact = [i for i, n in enumerate(self.trial_names) if n == name]
        if not exact:
            exact = [i for i, n in enumerate(self.trial_names) if n.endswith("_" + name)]
        if len(exact) != 1:
            raise ChannelError(f"{self.source}: trial {trial!r} not found (or ambiguous) among "
                               f"{list(self.trial_names)}")
        return exact[0]

    def trial(self, trial: str) -> TimeSeries:
        """The forces of one trial; ``time`` holds the percent of the cycle (0 … 100), values in N."""
        k = self.index(trial)
        return TimeSeries(self.percent_cycle, np.array(self.data[k]), list(self.labels),
                          ["N"] * len(self.labels), name=f"eTibia {self.trial_names[k]} (time = % cycle)")


def read_etibia(path, *, subject: str = "GC5", activity: str = "ngait_og") -> ETibiaData:
    """Read ``eTibia_data.mat`` (struct ``eTibia_data.<subject>.<activity>``).

    Parameters
    ----------
    path : str or os.PathLike
        MATLAB v5 file with fields ``trial_names`` (cell of str), ``colheaders`` (cell of str) and
        ``data`` (n_samples × n_columns × n_trials double, N).
    subject, activity : str
        Struct fields to read.

    Returns
    -------
    ETibiaData
        ``data`` reordered to (n_trials, n_samples, n_columns); trial order as stored in the file
        (for GC5: ss1, ss11, ss3, ss8, ss9).

    Raises
    ------
    InputFileError
        The file is missing or unreadable, or the struct path, fields or shapes are not as expected.
    """
    from scipy.io import loadmat

    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "eTibia .mat file not found")
    try:
        mat = loadmat(p, squeeze_me=True, struct_as_record=False)
    except Exception as exc:  # scipy raises ValueError/MatReadError/TypeError on bad files
        raise InputFileError(p, f"cannot read as a MATLAB v5 file ({exc})") from None
    where = f"eTibia_data.{subject}.{activity}"
    node = mat.get("eTibia_data")
    for field in (subject, activity):
        if node is None or not hasattr(node, field):
            have = [] if node is None else sorted(getattr(node, "_fieldnames", []))
            raise InputFileError(p, f"expected struct {where}; field {field!r} not found (found {have})")
        node = getattr(node, field)
    for field in ("trial_names", "colheaders", "data"):
        if not hasattr(node, field):
            raise InputFileError(p, f"{where}: field {field!r} missing (found {sorted(node._fieldnames)})")
    names = [str(x) for x in np.atleast_1d(node.trial_names)]
    labels = [str(x) for x in np.atleast_1d(node.colheaders)]
    data = np.asarray(node.data, dtype=float)
    if data.ndim == 2:
        data = data[:, :, None]
    if data.ndim != 3 or data.shape[1] != len(labels) or data.shape[2] != len(names):
        raise InputFileError(p, f"{where}.data: expected shape (n_samples, {len(labels)} columns, {len(names)} "
                                f"trials), found {data.shape}")
    if not np.all(np.isfinite(data)):
        raise InputFileError(p, f"{where}.data holds non-finite values")
    names = [n[:-4] if n.lower().endswith(".c3d") else n for n in names]
    return ETibiaData(tuple(names), tuple(labels), np.ascontiguousarray(np.transpose(data, (2, 0, 1))),
                      f"{p}:{where}")


@dataclass(frozen=True)
class OrthoLoadForce:
    """One OrthoLoad peak-phase mean hip contact force vector.

    Parameters
    ----------
    subject : str
        e.g. ``"H1"``.
    side : {"L", "R"}
        Implant side.
    activity : str
        ``"LW"`` level walking, ``"OLS"`` one-legged stance, ``"SU"`` standing up.
    body_weight : float, N
    force : ndarray of shape (3,), %BW
        Mean force components over the peak phase (x lateral, y anterior, z superior by the
        source's plot labels; sign convention not re-checked, see PROVENANCE.md).
    source : str
    """

    subject: str
    side: str
    activity: str
    body_weight: float
    force: np.ndarray
    source: str

    @property
    def magnitude(self) -> float:
        """Magnitude of the mean force vector, %BW."""
        return float(np.linalg.norm(self.force))


_ORTHOLOAD_NAME = re.compile(r"^(H\d+)([LR])_([A-Z]+)$")


def read_orthoload_force(path) -> OrthoLoadForce:
    """Read one ``H<n><L|R>_<activity>.xml`` file (``<struct><Weight_N/>`` then 3 ``<HJF_pBW/>``).

    Raises
    ------
    InputFileError
        Missing file, unparsable XML, a file name not of the form ``H1L_LW.xml``, a missing or
        non-numeric ``Weight_N``, or not exactly three finite ``HJF_pBW`` values.
    """
    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "OrthoLoad force XML not found")
    match = _ORTHOLOAD_NAME.match(p.stem)
    if match is None:
        raise InputFileError(p, f"expected a file name like 'H1L_LW.xml' (subject, side, activity), got {p.name!r}")
    try:
        root = ET.parse(p).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputFileError(p, f"cannot parse XML ({exc})") from None

    def number(text, what):
        try:
            value = float((text or "").strip())
        except ValueError:
            raise InputFileError(p, f"<{what}> must be a number, found {text!r}") from None
        if not math.isfinite(value):
            raise InputFileError(p, f"<{what}> must be finite, found {text!r}")
        return value

    w = root.find("Weight_N")
    if w is None:
        raise InputFileError(p, "<Weight_N> missing")
    weight = number(w.text, "Weight_N")
    if not weight > 0:
        raise InputFileError(p, f"<Weight_N> must be > 0 N, found {weight}")
    comps = [number(e.text, "HJF_pBW") for e in root.findall("HJF_pBW")]
    if len(comps) != 3:
        raise InputFileError(p, f"expected 3 <HJF_pBW> values (x, y, z), found {len(comps)}")
    subject, side, activity = match.groups()
    return OrthoLoadForce(subject, side, activity, weight, np.array(comps), str(p))


def read_orthoload_forces(folder, activity: str = "LW") -> tuple[OrthoLoadForce, ...]:
    """All ``H*_<activity>.xml`` files of ``folder``, ordered by subject number.

    Raises
    ------
    InputFileError
        ``folder`` is not a directory or holds no file for ``activity``.
    """
    d = Path(folder)
    if not d.is_dir():
        raise InputFileError(d, "OrthoLoad folder not found")
    files = [f for f in d.glob(f"H*_{activity}.xml") if _ORTHOLOAD_NAME.match(f.stem)]
    if not files:
        raise InputFileError(d, f"no OrthoLoad file H*_{activity}.xml found")
    files.sort(key=lambda f: int(_ORTHOLOAD_NAME.match(f.stem).group(1)[1:]))
    return tuple(read_orthoload_force(f) for f in files)


# --------------------------------------------------------------------------- in-vivo walking ranges
@dataclass(frozen=True)
class InVivoBand:
    """A published in-vivo range of the peak resultant joint contact force of one task, %BW.

    Parameters
    ----------
    joint : {"hip", "knee"}
    task : str
    low, high : float, %BW
    quantity : str
        What the range is a range of.
    source : str
        The citation (and how the range was read from it).
    """

    joint: str
    task: str
    low: float
    high: float
    quantity: str
    source: str

    def as_dict(self) -> dict:
        return {"joint": self.joint, "task": self.task, "low_percent_bw": self.low, "high_percent_bw": self.high,
                "quantity": self.quantity, "source": self.source}


#: In-vivo ranges of the peak resultant contact force in level walking, %BW.
#:
#: * hip: the range over the 10 OrthoLoad "Hip Joint III" subjects (Bergmann et al. 2016 [3]) of the
#:   magnitude of the mean hip contact force over the walking peak-force phase, 217-282 %BW (the
#:   OrthoLoad files of the HipJointForceModel repository [4]; :func:`orthoload_walking_range`
#:   recomputes it from them, tests/validation). A peak-phase mean is a little below the peak
#:   itself, so the upper end is a conservative limit for a flag.
#: * knee: 250-280 %BW, the range of peak tibial forces in walking on a laboratory floor over five
#:   instrumented-implant studies (D'Lima et al. 2013 [6], Table 1); the five subjects of Kutzner et
#:   al. 2010 [5] averaged 261 %BW.
IN_VIVO_WALKING_PEAKS = {
    "hip": InVivoBand("hip", "level walking", 217.0, 282.0,
                      "range over subjects of the peak-phase mean resultant hip contact force",
                      "Bergmann et al. 2016, OrthoLoad Hip Joint III, 10 subjects (level walking, H1-H10)"),
    "knee": InVivoBand("knee", "level walking", 250.0, 280.0,
                       "range of peak resultant tibiofemoral contact forces",
                       "D'Lima et al. 2013, Arthritis Res Ther 15:203, Table 1 (walking, 2.5-2.8 BW, five "
                       "instrumented-implant studies); Kutzner et al. 2010: mean 261 %BW"),
}

_JOINT_KINDS = (("hip", re.compile(r"^hip(_|$)")), ("knee", re.compile(r"^(walker_knee|knee|tibiofemoral)(_|$)")))


def joint_kind(joint: str) -> str | None:
    """``"hip"`` or ``"knee"`` for a joint (or ``<joint>_on_<body>_in_<frame>``) name, else None.

    ``hip_r``, ``hip_l``; ``knee_r``, ``walker_knee_l``; the patellofemoral joint is not the knee.
    """
    name = joint.split("_on_")[0]
    for kind, pattern in _JOINT_KINDS:
        if pattern.match(name):
            return kind
    return None


def in_vivo_band(joint: str, task: str = "level walking") -> InVivoBand | None:
    """The in-vivo range for ``joint`` (:func:`joint_kind`) and ``task``, or None when there is none."""
    band = IN_VIVO_WALKING_PEAKS.get(joint_kind(joint) or "")
    return band if band is not None and band.task == task else None


def orthoload_walking_range(folder) -> tuple[float, float]:
    """(min, max) over subjects of the OrthoLoad level-walking peak-phase force magnitude, %BW."""
    mags = [f.magnitude for f in read_orthoload_forces(folder, "LW")]
    return float(min(mags)), float(max(mags))
