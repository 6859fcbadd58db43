"""What a batch has to do: one scale job per subject with a static trial, one job per trial.

Each job carries its *record*: the checksums of every input file (trial files, model, its profile,
static trial, setups), the configuration, the body mass and side, whether a trial report is written,
and the myoforce version. Its key (:func:`~myoforce.pipeline.batch.store.digest` of the record) is
what makes a finished trial *done*: any change to any of them gives another key and the trial is
computed again; nothing else does. Paths are part of the record (the outputs name their inputs), so a
moved input file is a change too.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .manifest import BUILTIN_MODEL, Manifest, SubjectSpec, TrialSpec
from .store import SCALE_RECORD, digest, read_record, sha256_file, trial_dir, trial_record

__all__ = ["ScaleJob", "TrialJob", "Plan", "make_plan"]

_FORMAT = 1


@dataclass(frozen=True)
class ScaleJob:
    """Scale ``model`` to ``static`` once for ``subject`` into ``OUT/<subject>/scaled_model.osim``."""

    subject: str
    model: str
    static: str
    mass: float | None
    marker_set: str | None
    config: object          # RunConfig (scale_setup resolved)
    out: str                # the batch folder
    key: str
    record: dict

    @property
    def folder(self) -> Path:
        return Path(self.out) / self.subject


@dataclass(frozen=True)
class TrialJob:
    """One trial of one subject, as ``myoforce run`` would compute it."""

    subject: str
    trial: TrialSpec
    model: str
    config: object          # RunConfig of the subject
    mass: float | None
    side: str | None
    static: str | None
    trial_report: bool
    out: str
    key: str
    record: dict

    @property
    def label(self) -> str:
        return f"{self.subject}/{self.trial.name}"

    @property
    def folder(self) -> Path:
        return trial_dir(self.out, self.subject, self.trial.name)


@dataclass(frozen=True)
class Plan:
    """Every job of a manifest, and which of them are done already."""

    scales: tuple[ScaleJob, ...]
    trials: tuple[TrialJob, ...]
    done: frozenset[str]        # labels of trials whose record matches

    @property
    def todo(self) -> tuple[TrialJob, ...]:
        return tuple(t for t in self.trials if t.label not in self.done)

    def scale_needed(self, job: ScaleJob) -> bool:
        """Some trial of the subject is to do and the subject's scale record is missing or stale."""
        rec = read_record(job.folder, SCALE_RECORD)
        pending = any(t.subject == job.subject for t in self.todo)
        return pending and not (rec and rec.get("key") == job.key and Path(rec.get("path", "")).is_file())


def _file(path) -> dict | None:
    return None if path is None else {"path": str(path), "sha256": sha256_file(path)}


def _model_path(subject: SubjectSpec) -> str:
    if subject.model == BUILTIN_MODEL:
        from ...examples import example_model_path

        return str(example_model_path())
    return subject.model


def make_plan(manifest: Manifest, out) -> Plan:
    """The jobs of ``manifest`` for output folder ``out`` (input files are read and hashed here)."""
    from ... import __version__
    from ...model.profile import profile_path, read_model_profile

    out = str(Path(out).resolve())
    scales, trials, done = [], [], set()
    for s in manifest.subjects:
        model = _model_path(s)
        prof = profile_path(model)
        profile = read_model_profile(model)
        config = s.config if s.scale_setup is None else s.config.replace(scale_setup=s.scale_setup)
        model_rec = {"model": _file(model), "profile": _file(prof) if prof.is_file() else None}
        scale_key = None
        if s.static is not None:
            setup = config.scale_setup or profile.scale_setup
            rec = {"format": _FORMAT, "kind": "scale", "myoforce": __version__, "subject": s.name, **model_rec,
                   "static": _file(s.static), "setup": _file(setup), "marker_set": _file(s.marker_set),
                   "mass_kg": s.mass}
            scale_key = digest(rec)
            scales.append(ScaleJob(s.name, model, s.static, s.mass, s.marker_set, config, out, scale_key, rec))
        conf = config.as_dict()
        conf.pop("source", None)
        conf_files = {k: _file(conf[k]) for k in ("scale_setup", "actuators_file") if conf.get(k)}
        for t in s.trials:
            rec = {"format": _FORMAT, "kind": "trial", "myoforce": __version__, "subject": s.name, "trial": t.name,
                   "inputs": {k: _file(v) for k, v in t.files().items()}, "builtin": t.builtin, **model_rec,
                   "scale": scale_key, "mass_kg": s.mass, "side": s.side, "config": conf,
                   "config_files": conf_files, "trial_report": manifest.trial_report}
            job = TrialJob(s.name, t, model, config, s.mass, s.side, s.static, manifest.trial_report, out,
                           digest(rec), rec)
            trials.append(job)
            have = trial_record(job.folder)
            if have is not None and have.get("key") == job.key:
                done.add(job.label)
    return Plan(tuple(scales), tuple(trials), frozenset(done))

