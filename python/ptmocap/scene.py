"""Several subjects and objects in one volume (issue 28): a scene of body models.

A scene is the union of several body models, each marker and part name prefixed by its subject
(``alice:LASI``, ``wand2:body``), with no link between subjects (``cpp/ptm/label/scene.h``). The
:class:`~ptmocap.label.Labeler` labels it as one body: a point goes to at most one subject, and
identical rigid subjects (the paper's congruent polyhedra) are interchangeable parts. One frame
cannot tell identical subjects apart; along a stream the temporal prior keeps each one's name.

::

    from ptmocap.label import BodyModel, Labeler
    from ptmocap.scene import Scene
    scene = Scene.from_models([BodyModel.load("alice.yaml"), BodyModel.load("wand.yaml")],
                              names=["alice", "wand"], counts=[1, 3])   # alice, wand1..wand3
    lab = Labeler(scene.model, use_prior=True)
    scene.subject_names, scene.marker_subject       # per scene marker: its subject index

:func:`identity_counts` scores labels against the truth per subject, with identity swaps.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from . import _core
from .label import BodyModel

__all__ = ["Scene", "numbered_names", "model_prefix", "strip_prefix", "identity_counts"]


def numbered_names(base: str, count: int) -> list[str]:
    """``base1``..``baseN`` for a model used ``count`` times; ``[base]`` for one."""
    return list(_core.numbered_subject_names(str(base), int(count)))


def model_prefix(model: BodyModel) -> Optional[str]:
    """The subject prefix every marker of ``model`` carries (``Nick01`` for ``Nick01:LASI``), or None."""
    names = model.marker_names
    prefixes = {n.rsplit(":", 1)[0] for n in names if ":" in n}
    if len(prefixes) == 1 and all(":" in n for n in names):
        return prefixes.pop()
    return None


def strip_prefix(model: BodyModel) -> BodyModel:
    """``model`` with its subject prefix (:func:`model_prefix`) taken off marker and part names."""
    prefix = model_prefix(model)
    if prefix is None:
        return model
    cut = len(prefix) + 1
    data = model.to_core()
    data.marker_names = [n[cut:] for n in data.marker_names]
    parts = list(data.parts)
    for p in parts:
        if p.name.startswith(prefix + ":"):
            p.name = p.name[cut:]
    data.parts = parts
    return BodyModel.from_core(data, source=model.source)  # type: ignore[attr-defined]


class Scene:
    """Subjects (name, body model) labeled together as one body.

    Attributes
    ----------
    subject_names : list of str
    models : list of BodyModel
        Each subject's own model (names without the prefix).
    model : BodyModel
        The union, names ``subject:name``; markers and parts subject by subject.
    marker_subject : (M,) int
        Per marker of ``model``: its subject.
    part_subject : (P,) int
    first_marker : (S,) int
        Per subject: its first marker in ``model`` (its markers are contiguous, in its own order).
    """

    def __init__(self, names: Sequence[str], models: Sequence[BodyModel]) -> None:
        self.subject_names = [str(n) for n in names]
        self.models = list(models)
        try:
            body, ms, ps, fm, fp = _core.make_scene_model(self.subject_names, [m.to_core() for m in self.models])
        except ValueError as e:  # std::invalid_argument: names the subject
            raise ValueError(str(e)) from None
        self.model = BodyModel.from_core(body)  # type: ignore[attr-defined]
        self.marker_subject = np.asarray(ms, dtype=np.int64)
        self.part_subject = np.asarray(ps, dtype=np.int64)
        self.first_marker = np.asarray(fm, dtype=np.int64)
        self.first_part = np.asarray(fp, dtype=np.int64)
        if self.model.marker_names != [f"{n}:{m}" for n, mod in zip(self.subject_names, self.models)
                                       for m in mod.marker_names]:
            raise AssertionError("scene: the union's marker order is not subject by subject")

    @classmethod
    def from_models(cls, models: Sequence[BodyModel], names: Optional[Sequence[str]] = None,
                    counts: Optional[Sequence[int]] = None) -> "Scene":
        """One subject per model, or ``counts[k]`` identical ones named ``name1``..``nameN``.
        A model's own subject prefix is taken off; its name is ``names[k]``, else that prefix,
        else its file's stem (``wand`` for wand.yaml), else ``subject{k+1}``."""
        models = list(models)
        if not models:
            raise ValueError("scene: no model")
        if names is not None and len(names) != len(models):
            raise ValueError(f"scene: {len(names)} names for {len(models)} models (give one per model)")
        if counts is not None and len(counts) != len(models):
            raise ValueError(f"scene: {len(counts)} counts for {len(models)} models (give one per model)")
        all_names: list[str] = []
        all_models: list[BodyModel] = []
        for k, m in enumerate(models):
            stem = Path(m.source).stem if m.source else None
            base = names[k] if names is not None else (model_prefix(m) or stem or f"subject{k + 1}")
            bare = strip_prefix(m)
            for n in numbered_names(base, counts[k] if counts is not None else 1):
                all_names.append(n)
                all_models.append(bare)
        return cls(all_names, all_models)

    @property
    def num_subjects(self) -> int:
        return len(self.subject_names)

    def subject_of(self, marker: np.ndarray) -> np.ndarray:
        """Subject index per scene marker index (-1 stays -1)."""
        marker = np.asarray(marker)
        return np.where(marker >= 0, self.marker_subject[np.clip(marker, 0, None)], -1)

    def local_marker(self, marker: np.ndarray) -> np.ndarray:
        """Index in its own subject's model per scene marker index (-1 stays -1)."""
        marker = np.asarray(marker)
        s = self.subject_of(marker)
        return np.where(marker >= 0, marker - self.first_marker[np.clip(s, 0, None)], -1)


def identity_counts(scene: Scene, assignment: np.ndarray, truth_subject: np.ndarray, truth_marker: np.ndarray,
                    interchangeable: bool = False, stream_starts: Sequence[int] = (0,)) -> dict:
    """Scores scene labels per subject.

    Parameters
    ----------
    assignment : (F, N) int
        Scene marker index per point, -1 unlabeled.
    truth_subject, truth_marker : (F, N) int
        The true subject and its own marker index per point; -1 for a ghost, -2 for padding.
    interchangeable : bool
        Identical subjects: a subject's identity is the true subject it first labels in each
        stream (one frame cannot tell them apart); otherwise it is the subject of the same index.
    stream_starts : frames where the temporal prior restarts.

    A label is correct when its own marker is the point's and its subject is the identity of the
    point's subject. An identity swap is a frame where a subject's labels go (by majority) to
    another true subject than in the last frame it labeled, within a stream.

    Returns {"labeled", "correct", "wrong", "swaps", "per_subject": {name: (labeled, correct)}}.
    """
    a = np.asarray(assignment)
    ts = np.asarray(truth_subject)
    tm = np.asarray(truth_marker)
    s_count = scene.num_subjects
    starts = set(int(s) for s in stream_starts)
    identity = np.arange(s_count)
    last = np.full(s_count, -1)
    labeled = correct = swaps = 0
    per = {n: [0, 0] for n in scene.subject_names}
    for f in range(a.shape[0]):
        if f in starts:
            last[:] = -1
            if interchangeable:
                identity = np.full(s_count, -1)
        sub = scene.subject_of(a[f])
        loc = scene.local_marker(a[f])
        for s in range(s_count):
            mine = sub == s
            if not mine.any():
                continue
            real = ts[f][mine]
            real = real[real >= 0]
            if len(real):
                major = int(np.bincount(real, minlength=s_count).argmax())
                if last[s] >= 0 and major != last[s]:
                    swaps += 1
                last[s] = major
                if interchangeable and identity[s] < 0:
                    identity[s] = major
            ok = (ts[f][mine] >= 0) & (ts[f][mine] == identity[s]) & (tm[f][mine] == loc[mine])
            n_ok = int(ok.sum())
            labeled += int(mine.sum())
            correct += n_ok
            per[scene.subject_names[s]][0] += int(mine.sum())
            per[scene.subject_names[s]][1] += n_ok
    return {"labeled": labeled, "correct": correct, "wrong": labeled - correct, "swaps": swaps,
            "per_subject": {k: tuple(v) for k, v in per.items()}}
