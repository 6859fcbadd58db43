"""Models kept loaded between runs of :func:`~myoforce.pipeline.run_pipeline` in one process.

``myoforce run`` loads its model (OpenSim: read the ``.osim``, ``initSystem``) and, for the
musculotendon geometry, a private initialized copy of it, once per trial. A process that runs many
trials of one subject (a worker of ``myoforce batch``) passes one :class:`ModelSession` to every
run instead: the model file is read once per content, and the geometry copy is made once per
model. Each run gets a fresh copy of the copy's default state, so a trial's results do not depend
on which trials the process ran before (tests/test_batch_session.py checks this file by file).

The stages never modify the shared :class:`~myoforce.model.osim.OsimModel` (those that change a
model work on :meth:`~myoforce.model.osim.OsimModel.fresh`), which is what makes it shareable.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from pathlib import Path

__all__ = ["ModelSession"]


class ModelSession:
    """Loaded models and their geometry set-up, reused across trials (one per process).

    Parameters
    ----------
    max_models : int, default 4
        Models kept at once (least recently used dropped first); a worker of a batch usually
        holds the model of one or two subjects.

    Attributes
    ----------
    loads : int
        Model files read (``load_model``) so far.
    reuses : int
        Times a kept model was handed out instead of being read again.
    """

    def __init__(self, max_models: int = 4):
        if not isinstance(max_models, int) or max_models < 1:
            raise ValueError(f"max_models must be a positive integer, got {max_models!r}")
        self.max_models = max_models
        self._models: OrderedDict[tuple[str, str], tuple] = OrderedDict()
        self.loads = 0
        self.reuses = 0

    def _entry(self, path) -> list:
        from ..model.osim import load_model

        p = Path(path).resolve()
        try:
            digest = hashlib.sha256(p.read_bytes()).hexdigest()
        except OSError:
            digest = ""  # load_model raises the typed error for a missing file
        key = (str(p), digest)
        if key in self._models:
            self._models.move_to_end(key)
            self.reuses += 1
            return self._models[key]
        entry = [load_model(p), None]  # [OsimModel, (geometry copy, its default state) or None]
        self.loads += 1
        self._models[key] = entry
        while len(self._models) > self.max_models:
            self._models.popitem(last=False)
        return entry

    def load_model(self, path):
        """The :class:`~myoforce.model.osim.OsimModel` of ``path``, read once per file content."""
        return self._entry(path)[0]

    def geometry_setup(self, model):
        """``(opensim.Model, SimTK.State)``: the private initialized copy of ``model`` that
        :func:`myoforce.model.geometry.geometry_of_loaded_model` evaluates, made once per model,
        with a new copy of its default state on every call."""
        from ..backends import import_opensim
        from ..model.muscle_parameters import load_model_copy

        for entry in self._models.values():
            if entry[0] is model:
                break
        else:
            raise ValueError("geometry_setup: the model was not loaded by this session (use load_model)")
        if entry[1] is None:
            copy, state, _, _ = load_model_copy(model)
            entry[1] = (copy, state)
        copy, state = entry[1]
        return copy, import_opensim().State(state)
