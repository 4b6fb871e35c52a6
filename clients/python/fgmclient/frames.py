"""Frames as numpy arrays with sample times."""
from dataclasses import dataclass, field

import numpy as np

from ._proto import pb

DATATYPES = {0: "fgl", 1: "fgh", 2: "fge"}


@dataclass
class Frame:
    probe: str
    topic: str
    datatype: str
    sequence: int
    sample_rate: float
    t: np.ndarray          # unix seconds of each sample: start_time + i / sample_rate
    bx: np.ndarray         # nT (SSL or DSL, see coordinates); NaN where not calibratable
    by: np.ndarray
    bz: np.ndarray
    coordinates: str = "ssl"
    cal_time: float = 0.0
    cal_version: int = 0
    flags: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def b(self):
        """(n, 3) array of the vectors."""
        return np.column_stack([self.bx, self.by, self.bz])


def frame_from_ssl(payload, topic=""):
    f = pb.SslFrame.FromString(payload)
    n = len(f.bx)
    t = f.start_time + np.arange(n, dtype=float) / f.sample_rate if n else np.zeros(0)
    return Frame(probe=f.probe, topic=topic or f.probe, datatype=DATATYPES.get(f.datatype, "?"), sequence=f.sequence,
                 sample_rate=f.sample_rate, t=t, bx=np.array(f.bx), by=np.array(f.by), bz=np.array(f.bz),
                 coordinates=pb.Coordinates.Name(f.coordinates).lower(), cal_time=f.cal_time,
                 cal_version=f.cal_version, flags=f.flags,
                 extra={"cal_file": f.cal_file, "filter_model": f.filter_model, "spin_period": f.spin_period})


@dataclass
class SpinFit:
    """One spin fit (proto SpinFit, topic fgs/<probe>): B in DSL from the fit,
    a, sigma, npoints; gse/gsm (3 values) when the daemon publishes them."""
    probe: str
    datatype: str
    time: float
    b_dsl: np.ndarray
    a: float
    sigma: float
    npoints: int
    gse: np.ndarray = None
    gsm: np.ndarray = None
    topic: str = ""


def spin_fit_from_payload(payload, topic=""):
    f = pb.SpinFit.FromString(payload)
    return SpinFit(probe=f.probe, datatype=DATATYPES.get(f.datatype, "?"), time=f.time,
                   b_dsl=np.array([f.bx, f.by, f.bz]), a=f.a, sigma=f.sigma, npoints=f.npoints,
                   gse=np.array(f.gse) if len(f.gse) == 3 else None, gsm=np.array(f.gsm) if len(f.gsm) == 3 else None,
                   topic=topic or f"fgs/{f.probe}")
