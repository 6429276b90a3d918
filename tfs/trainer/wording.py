"""The findings of a comparison in words, each with its numbers (:class:`Deviation`, :func:`describe`).

A finding is reported when it is both unusual for the reference (more than 2 spreads, :math:`|z| > 2`) and large
enough to matter to a therapist: 5 deg of amplitude or start posture, 3 deg RMS of course, 15 % of duration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .features import Features
from .reference import Reference

__all__ = ["Deviation", "Description", "describe"]


@dataclass(frozen=True, kw_only=True)
class Deviation:
    """One finding in words, with its numbers.

    Parameters
    ----------
    kind : str
        ``'shape'``, ``'amplitude'``, ``'start'`` or ``'timing'``.
    joint : str or None
        The DOF (None for timing).
    segment : int or None
        1-based segment (None for the start posture).
    value : float
        The difference from the reference, in ``unit``.
    unit : str
        ``'deg'`` or ``'ratio'`` (duration over the reference's).
    z : float
        The difference in spreads of the reference's demonstrations.
    text : str
        The sentence shown to the user.
    """

    kind: str
    joint: str | None
    segment: int | None
    value: float
    unit: str
    z: float
    text: str

    def to_dict(self) -> dict:
        """The finding as a JSON object."""
        return {"kind": self.kind, "joint": self.joint, "segment": self.segment, "value": self.value,
                "unit": self.unit, "z": self.z, "text": self.text}


@dataclass(frozen=True, kw_only=True)
class Description:
    """The numbers and findings of one comparison (:func:`describe`).

    Parameters
    ----------
    per_dof : dict of str to dict
        Joint to its numbers (amplitude difference per segment [deg], shape RMS [deg], start difference [deg]
        and their z).
    per_segment : list of dict
        Per segment: duration, reference duration, ratio, timing z and a label.
    deviations : tuple of Deviation
        The findings, largest :math:`|z|` first.
    """

    per_dof: dict
    per_segment: list
    deviations: tuple


def _segment_label(ref: Reference, k: int) -> str:
    """Segment ``k`` (0-based) named by the DOF that moves most in it in the reference."""
    G = ref.mean["amplitude"].reshape(ref.n_segments, -1)[k]
    d = int(np.argmax(np.abs(G)))
    verb = "increases" if G[d] > 0 else "decreases"
    return f"segment {k + 1} (where {_pretty(ref.joint_names[d])} {verb} by {abs(math.degrees(G[d])):.0f} deg)"


def _pretty(name: str) -> str:
    """A joint name for a sentence (underscores as spaces)."""
    return name.replace("_", " ")


def describe(reference: Reference, f: Features, z: dict) -> Description:
    """The per-DOF and per-segment numbers of ``f`` against ``reference``, and the findings in words.

    Parameters
    ----------
    reference : Reference
    f : Features
        Features of the recording, aligned (:meth:`Reference.align`).
    z : dict of str to ndarray
        ``reference.z(f)``.

    Returns
    -------
    Description
    """
    K, Dn = reference.n_segments, len(reference.joint_names)
    N = f.U.shape[2]
    v = f.vector(reference.settings)
    dG = (v["amplitude"] - reference.mean["amplitude"]).reshape(K, Dn)
    zG = z["amplitude"].reshape(K, Dn)
    dS = v["shape"].reshape(K, Dn, N) - reference.mean["shape"].reshape(K, Dn, N)
    shape_rms = np.sqrt(np.sum(dS ** 2, axis=2))  # RMS over normalised time of the displacement difference [rad]
    zS = np.sqrt(np.mean(z["shape"].reshape(K, Dn, N) ** 2, axis=2))
    d_start = v["start"] - reference.mean["start"]
    devs: list[Deviation] = []
    per_dof = {}
    for d, jn in enumerate(reference.joint_names):
        per_dof[jn] = {
            "amplitude_difference_deg": [math.degrees(x) for x in dG[:, d]],
            "amplitude_z": zG[:, d].tolist(),
            "shape_rms_deg": [math.degrees(x) for x in shape_rms[:, d]],
            "shape_z": zS[:, d].tolist(),
            "start_difference_deg": math.degrees(d_start[d]),
            "start_z": float(z["start"][d]),
        }
        for k in range(K):
            if abs(zG[k, d]) > 2 and abs(math.degrees(dG[k, d])) >= 5:
                more = "more" if abs(v["amplitude"].reshape(K, Dn)[k, d]) > abs(
                    reference.mean["amplitude"].reshape(K, Dn)[k, d]) else "less"
                devs.append(Deviation(kind="amplitude", joint=jn, segment=k + 1, value=math.degrees(dG[k, d]),
                                      unit="deg", z=float(zG[k, d]),
                                      text=f"{_pretty(jn)} moves {abs(math.degrees(dG[k, d])):.0f} deg {more} than the "
                                           f"reference in {_segment_label(reference, k)}"))
            if zS[k, d] > 2 and math.degrees(shape_rms[k, d]) >= 3:
                devs.append(Deviation(kind="shape", joint=jn, segment=k + 1, value=math.degrees(shape_rms[k, d]),
                                      unit="deg", z=float(zS[k, d]),
                                      text=f"{_pretty(jn)} follows another course than the reference in "
                                           f"{_segment_label(reference, k)} (RMS {math.degrees(shape_rms[k, d]):.0f} "
                                           "deg apart over the segment)"))
        if abs(z["start"][d]) > 2 and abs(math.degrees(d_start[d])) >= 5:
            word = "higher" if d_start[d] > 0 else "lower"
            devs.append(Deviation(kind="start", joint=jn, segment=None, value=math.degrees(d_start[d]), unit="deg",
                                  z=float(z["start"][d]),
                                  text=f"the exercise starts with {_pretty(jn)} {abs(math.degrees(d_start[d])):.0f} deg "
                                       f"{word} than the reference's start posture"))
    per_segment = []
    ref_dur = np.exp(reference.mean["timing"])
    for k in range(K):
        ratio = float(f.duration_s[k] / ref_dur[k])
        per_segment.append({"segment": k + 1, "duration_s": float(f.duration_s[k]),
                            "reference_duration_s": float(ref_dur[k]), "ratio": ratio,
                            "timing_z": float(z["timing"][k]), "label": _segment_label(reference, k)})
        if abs(z["timing"][k]) > 2 and abs(ratio - 1) >= 0.15:
            word = "slower" if ratio > 1 else "faster"
            devs.append(Deviation(kind="timing", joint=None, segment=k + 1, value=ratio, unit="ratio",
                                  z=float(z["timing"][k]),
                                  text=f"{_segment_label(reference, k)} takes {f.duration_s[k]:.1f} s, "
                                       f"{abs(ratio - 1) * 100:.0f} % {word} than the reference's "
                                       f"{ref_dur[k]:.1f} s"))
    devs.sort(key=lambda x: -abs(x.z))
    return Description(per_dof=per_dof, per_segment=per_segment, deviations=tuple(devs))
