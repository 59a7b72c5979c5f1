"""rangefit from Python: ballistic-range trajectory reconstruction.

The fitting, simulation, planning, stability and campaign code is the Rust library, called with
the GIL released; this module adds the Pythonic layer: numpy arrays, an optional pandas
DataFrame, and results as the dictionaries of the JSON files the CLI writes. See docs/python.md.

    >>> import rangefit
    >>> shot = rangefit.load_shot("tests/data/reference/REF-CAP-01.toml")
    >>> result = rangefit.fit(shot, rangefit.FitConfig("tests/data/ref-cap-01.fit.toml"))
    >>> result.status, result.coefficients["Cm.a1"]
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _rangefit
from ._rangefit import RangefitError

__all__ = [
    "RangefitError",
    "Shot",
    "FitConfig",
    "FitResult",
    "CampaignResult",
    "load_shot",
    "load_fit",
    "fit",
    "simulate",
    "plan",
    "stability",
    "campaign",
    "flight",
    "report",
    "CHANNELS",
]

__version__: str = _rangefit.__version__

PathLike = Union[str, "os.PathLike[str]"]

#: The measurement channels, in the column order of `Shot.values` and `FitResult.residuals`.
CHANNELS = ("x", "y", "z", "pitch", "yaw", "roll")
_RESIDUAL_UNITS = ("mm", "mm", "mm", "deg", "deg", "deg")


class Shot:
    """A loaded, validated shot: its stations as numpy arrays (``load_shot``).

    Values are in file units: positions in m, angles in deg; NaN where a cell is not measured.
    """

    __slots__ = ("_inner", "_cache")

    def __init__(self, inner: "_rangefit.Shot") -> None:
        self._inner = inner
        self._cache: Dict[str, Any] = {}

    @property
    def id(self) -> str:
        """Shot id."""
        return self._inner.id

    @property
    def path(self) -> str:
        """The shot file, as given."""
        return self._inner.path

    @property
    def table_path(self) -> str:
        """The measurement table (CSV) file."""
        return self._inner.table_path

    @property
    def facility(self) -> str:
        """Name of the facility the shot was fired in."""
        return self._inner.facility

    @property
    def warnings(self) -> List[str]:
        """Non-fatal findings of the loader, each naming file and line."""
        return self._inner.warnings

    @property
    def station(self) -> List[str]:
        """Station id of each observation, in time order."""
        return self._inner.station

    @property
    def line(self) -> np.ndarray:
        """1-based line of each observation in the table file."""
        return np.asarray(self._inner.line, dtype=np.int64)

    @property
    def t_s(self) -> np.ndarray:
        """Station times, s."""
        return self._inner.t_s

    def _values(self) -> np.ndarray:
        if "values" not in self._cache:
            v = np.array(self._inner.values, copy=True)
            v[:, 3:] = np.degrees(v[:, 3:])
            v.setflags(write=False)
            self._cache["values"] = v
        return self._cache["values"]

    @property
    def values(self) -> np.ndarray:
        """Measured values, shape (n, 6): x, y, z in m, pitch, yaw, roll in deg; NaN = not measured."""
        return self._values()

    @property
    def sigma(self) -> np.ndarray:
        """1-σ of each cell, shape (n, 6): m and deg."""
        s = np.array(self._inner.sigma, copy=True)
        s[:, 3:] = np.degrees(s[:, 3:])
        return s

    x_m = property(lambda self: self._values()[:, 0], doc="Range-frame X of the CG, m.")
    y_m = property(lambda self: self._values()[:, 1], doc="Range-frame Y of the CG, m.")
    z_m = property(lambda self: self._values()[:, 2], doc="Range-frame Z of the CG, m.")
    pitch_deg = property(lambda self: self._values()[:, 3], doc="Pitch θ, deg.")
    yaw_deg = property(lambda self: self._values()[:, 4], doc="Yaw ψ, deg.")
    roll_deg = property(lambda self: self._values()[:, 5], doc="Roll φ, deg (NaN if not measured).")

    @property
    def body(self) -> Dict[str, Any]:
        """Mass and inertia of the model (the fields of the fit result's ``body``)."""
        return json.loads(self._inner.body_json())

    @property
    def atmosphere(self) -> Dict[str, Any]:
        """The still air of the test (the fields of the fit result's ``atmosphere``)."""
        return json.loads(self._inner.atmosphere_json())

    def to_dataframe(self) -> Any:
        """The stations as a pandas DataFrame (needs pandas): station, t_s, x_m … roll_deg, line."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Shot.to_dataframe needs pandas: pip install pandas") from e
        v = self._values()
        cols = {"station": self.station, "t_s": self.t_s}
        for i, name in enumerate(("x_m", "y_m", "z_m", "pitch_deg", "yaw_deg", "roll_deg")):
            cols[name] = v[:, i]
        cols["line"] = self.line
        return pd.DataFrame(cols)

    @property
    def stations(self) -> Any:
        """The stations: a pandas DataFrame when pandas is installed, else a dict of numpy arrays."""
        try:
            return self.to_dataframe()
        except ImportError:
            v = self._values()
            d: Dict[str, Any] = {"station": np.asarray(self.station), "t_s": self.t_s}
            for i, name in enumerate(("x_m", "y_m", "z_m", "pitch_deg", "yaw_deg", "roll_deg")):
                d[name] = v[:, i]
            return d

    def __len__(self) -> int:
        return len(self._inner.station)

    def __repr__(self) -> str:
        return f"Shot(id={self.id!r}, facility={self.facility!r}, stations={len(self)})"


def load_shot(path: PathLike) -> Shot:
    """Load and validate a shot file ``<id>.toml`` (with its table ``<id>.csv``).

    Raises RangefitError with ``.file``, ``.line`` and ``.field`` of the bad input.
    """
    return Shot(_rangefit.load_shot(os.fspath(path)))


class FitConfig:
    """A fit configuration: which terms are free, held, bounded; the fit settings.

    ``FitConfig()`` is the default linear model (CA.a0, CN.a1, Cm.a1, Cmqs.a0);
    ``FitConfig("fit.toml")`` or ``FitConfig.from_path(p)`` reads a file (as ``--config``);
    ``FitConfig.from_toml(text)`` parses TOML text; ``FitConfig(terms={"CA": ["a0"], …},
    fixed={"Clp.a0": -0.015}, settings={...})`` takes the fields of the file as keyword arguments.
    """

    __slots__ = ("_inner",)

    def __init__(self, path: Optional[PathLike] = None, **fields: Any) -> None:
        if path is not None and fields:
            raise TypeError("FitConfig: give a path or keyword arguments, not both")
        if path is not None:
            self._inner = _rangefit.FitConfig.from_path(os.fspath(path))
        elif fields:
            self._inner = _rangefit.FitConfig.from_json(json.dumps(fields))
        else:
            self._inner = _rangefit.FitConfig.default()

    @classmethod
    def _wrap(cls, inner: "_rangefit.FitConfig") -> "FitConfig":
        c = cls.__new__(cls)
        c._inner = inner
        return c

    @classmethod
    def from_path(cls, path: PathLike) -> "FitConfig":
        """Read a fit configuration file (a ``[select]`` table is ignored, as by ``fit`` without ``--select``)."""
        return cls._wrap(_rangefit.FitConfig.from_path(os.fspath(path)))

    @classmethod
    def from_toml(cls, text: str, name: str = "<string>") -> "FitConfig":
        """Parse TOML text; ``name`` stands for the file in errors."""
        return cls._wrap(_rangefit.FitConfig.from_toml(text, name))

    @property
    def free_terms(self) -> List[str]:
        """Keys of the free terms, e.g. ``["CA.a0", "CN.a1", …]``."""
        return self._inner.free_terms

    @property
    def fixed_terms(self) -> Dict[str, float]:
        """Held terms and their values."""
        return dict(self._inner.fixed_terms)

    @property
    def mach_ref(self) -> Optional[float]:
        """Reference Mach (None: the shot's mean Mach)."""
        return self._inner.mach_ref

    def __repr__(self) -> str:
        return f"FitConfig(free_terms={self.free_terms!r})"


class FitResult:
    """The result of a fit. ``to_dict()`` is the CLI's ``<id>.fit.json``; the properties are views of it."""

    __slots__ = ("_inner", "_dict")

    def __init__(self, inner: "_rangefit.FitResult") -> None:
        self._inner = inner
        self._dict: Optional[Dict[str, Any]] = None

    def to_json(self) -> str:
        """The result as the CLI writes it to ``<id>.fit.json``."""
        return self._inner.to_json()

    def to_dict(self) -> Dict[str, Any]:
        """The result as a dict: ``json.load`` of the CLI's ``<id>.fit.json`` (a fresh copy)."""
        return json.loads(self._inner.to_json())

    def _d(self) -> Dict[str, Any]:
        if self._dict is None:
            self._dict = self.to_dict()
        return self._dict

    @property
    def shot(self) -> str:
        """Shot id."""
        return self._inner.shot_id

    @property
    def status(self) -> str:
        """``converged``, ``max_iterations``, ``stalled``, ``singular`` … as the CLI prints it."""
        return self._inner.status

    @property
    def converged(self) -> bool:
        """Whether the status is a success."""
        return self._inner.converged

    @property
    def reduced_chi2(self) -> float:
        """Reduced χ² of the fit."""
        return self._inner.reduced_chi2

    @property
    def coefficients(self) -> Dict[str, float]:
        """Estimate of each term, by key (``"Cm.a1"`` …), free and held."""
        return {c["key"]: c["value"] for c in self._d()["coefficients"]}

    @property
    def sigmas(self) -> Dict[str, Optional[float]]:
        """1-σ of each term (None when held or at a bound)."""
        return {c["key"]: c["sigma"] for c in self._d()["coefficients"]}

    @property
    def flags(self) -> List[Dict[str, Any]]:
        """The fit's flags (``kind``, ``message`` …)."""
        return self._d()["flags"]

    @property
    def trims(self) -> List[Dict[str, Any]]:
        """The trims of the fitted C_m in (0°, 180°) (``trim`` of the fit JSON: ``alpha_eq_deg``,
        ``sigma_deg``, ``cm_alpha``, ``cmqs``, ``reduced_frequency``, ``stable`` …); empty for a
        body whose only trim is α_t = 0."""
        return list(self._d().get("trim", []))

    @property
    def spin(self) -> Optional[Dict[str, Any]]:
        """How the fit estimated a spin the shot does not measure nor the configuration give
        (``start.spin`` of the fit JSON: ``source`` ``"motion"`` or ``"twist"``, ``p_rad_s`` of
        the start, ``sigma_rad_s``, ``twist_calibres``); None otherwise. The fitted spin is the
        initial state's ``p_rad_s``."""
        return self._d()["start"].get("spin")

    @property
    def priors(self) -> List[Dict[str, Any]]:
        """The fit's priors and what it made of them (``priors`` of the fit JSON: ``name``,
        ``source``, ``value``, ``sigma``, ``posterior``, ``sigma_posterior``, ``sigma_data``,
        ``data_share``, ``z``); empty for a fit without priors. Each term's data-only σ is
        ``sigma_data`` in ``coefficients``."""
        return list(self._d().get("priors", []))

    @property
    def prior_test(self) -> Optional[Dict[str, Any]]:
        """The prior–data conflict test (``chi2``, ``dof``, ``p_value``, ``threshold``); None
        without priors. A conflict is also the flag ``prior_conflict``."""
        return self._d().get("prior_test")

    @property
    def parameter_names(self) -> List[str]:
        """Names of the rows of ``correlation`` and ``covariance`` (aero terms, then states)."""
        return list(self._d()["correlation"]["names"])

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the free, non-bound parameters (``parameter_names`` order)."""
        return np.asarray(self._d()["correlation"]["matrix"], dtype=float).reshape(
            len(self.parameter_names), len(self.parameter_names)
        )

    def _sigma_by_name(self) -> Dict[str, Optional[float]]:
        d = self._d()
        s: Dict[str, Optional[float]] = {c["key"]: c["sigma"] for c in d["coefficients"]}
        for p in d["initial_state"]["values"]:
            s[p["name"]] = p["sigma"]
        return s

    @property
    def covariance(self) -> np.ndarray:
        """Covariance of the free parameters, σᵢ σⱼ ρᵢⱼ in ``parameter_names`` order (file units)."""
        names = self.parameter_names
        by_name = self._sigma_by_name()
        s = np.array([np.nan if by_name.get(n) is None else by_name[n] for n in names], dtype=float)
        return self.correlation * np.outer(s, s)

    @property
    def stations(self) -> List[str]:
        """Station id of each residual row."""
        return [r["station"] for r in self._d()["stations"]]

    @property
    def residuals(self) -> np.ndarray:
        """Residuals, shape (n, 6): x, y, z in mm, pitch, yaw, roll in deg; NaN where not measured."""
        rows = self._d()["stations"]
        return np.array(
            [[np.nan if v is None else v for v in r["residual"]] for r in rows], dtype=float
        ).reshape(len(rows), 6)

    @property
    def normalized_residuals(self) -> np.ndarray:
        """Residuals divided by their σ, shape (n, 6)."""
        rows = self._d()["stations"]
        return np.array(
            [[np.nan if v is None else v for v in r["normalized"]] for r in rows], dtype=float
        ).reshape(len(rows), 6)

    @property
    def t_s(self) -> np.ndarray:
        """Station times of the residual rows, s."""
        return np.array([r["t_s"] for r in self._d()["stations"]], dtype=float)

    def residuals_dataframe(self) -> Any:
        """The residuals as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        r = self.residuals
        cols: Dict[str, Any] = {"station": self.stations, "t_s": self.t_s}
        for i, (c, u) in enumerate(zip(CHANNELS, _RESIDUAL_UNITS)):
            cols[f"{c}_{u}"] = r[:, i]
        return pd.DataFrame(cols)

    def __repr__(self) -> str:
        return (
            f"FitResult(shot={self.shot!r}, status={self.status!r}, "
            f"reduced_chi2={self.reduced_chi2:.4g})"
        )


def load_fit(path: PathLike) -> FitResult:
    """Read a fit result file ``<id>.fit.json`` written by the CLI (or by ``FitResult.to_json``)."""
    return FitResult(_rangefit.FitResult.from_path(os.fspath(path)))


def _config(config: Union[FitConfig, PathLike, None]) -> Optional["_rangefit.FitConfig"]:
    if config is None:
        return None
    if isinstance(config, FitConfig):
        return config._inner
    return FitConfig.from_path(config)._inner


def fit(
    shot: Union[Shot, PathLike],
    config: Union[FitConfig, PathLike, None] = None,
    *,
    whiteness: bool = True,
) -> FitResult:
    """Fit a shot as ``rangefit fit`` does (the fit, then the residual whiteness test).

    ``whiteness=False`` leaves out the whiteness test (no ``whiteness`` block, no
    ``sigma_colored``), as a campaign without ``whiteness = true`` does.

    ``config``: a FitConfig, a path to a fit configuration, or None for the default linear model.
    The GIL is released during the fit: fits on several threads run in parallel.
    A fit that runs but does not converge is a status, not an exception.
    """
    s = shot if isinstance(shot, Shot) else load_shot(shot)
    return FitResult(_rangefit.fit(s._inner, _config(config), whiteness))


def report(result: FitResult, out: PathLike, shot: Optional[Shot] = None) -> List[str]:
    """Write the shot report (PNG figures and the PDF) into ``out``; returns the files written.

    The shot is ``shot``, else the one fitted, else the result's ``shot_file`` (as recorded, else
    beside the result file it was read from, as ``rangefit report`` finds it).
    """
    return _rangefit.report(result._inner, os.fspath(out), None if shot is None else shot._inner)


def simulate(spec: PathLike, seed: Optional[int] = None, out: Optional[PathLike] = None) -> Shot:
    """Simulate a shot from a spec (``seed`` overrides the spec's) into ``out`` (default: a new
    temporary folder) and return it loaded; its ``path`` is the shot file written."""
    folder = tempfile.mkdtemp(prefix="rangefit-sim-") if out is None else os.fspath(out)
    return load_shot(_rangefit.simulate(os.fspath(spec), folder, seed))


def plan(path: PathLike, out: Optional[PathLike] = None) -> Dict[str, Any]:
    """Evaluate a plan file: the predicted σ of every term (the CLI's ``plan.json`` as a dict).

    With ``out``, also writes ``plan.json``, ``plan.csv``, the figures and ``plan.pdf`` there.
    """
    return json.loads(_rangefit.plan(os.fspath(path), None if out is None else os.fspath(out)))


def stability(
    result: Union[FitResult, PathLike],
    mach: Optional[Sequence[float]] = None,
    amplitudes: Optional[Sequence[float]] = None,
    up_to: Optional[float] = None,
    samples: int = 4000,
    seed: int = 0,
    uncertainty: str = "total",
    about: Optional[float] = None,
    allow_unconverged: bool = False,
) -> Dict[str, Any]:
    """Dynamic stability, as ``rangefit stability`` (its ``.stability.json`` as a dict).

    ``result``: a FitResult, or the path of a fit result (``<id>.fit.json``) or a group result
    (``<group>.group.json``, e.g. from ``campaign(…, out=…)``); for a group, ``uncertainty`` is
    ``"total"`` (its shared terms with the shot-to-shot scatter, the default) or
    ``"statistical"``. ``mach``: Mach numbers (default: 5 over the fit's span); ``amplitudes``:
    deg (default 2, 5, 10, 15); ``up_to``: the limit-cycle question's range, deg;
    ``samples``/``seed``: its samples; ``about``: the trim to analyse about, deg (``--about``;
    default the stable trim inside the measured α_t, else 0°). A result that did not converge is
    refused unless ``allow_unconverged`` (``--allow-unconverged``; the notes record it).
    """
    machs = [float(m) for m in (mach or [])]
    amps = [float(a) for a in (amplitudes or [])]
    if isinstance(result, FitResult):
        if uncertainty != "total":
            raise TypeError("stability: `uncertainty` is for a group result file, not a FitResult")
        text = _rangefit.stability(
            result._inner, machs, amps, up_to, samples, seed, about, allow_unconverged
        )
    else:
        text = _rangefit.stability_file(
            os.fspath(result), machs, amps, up_to, samples, seed, uncertainty, about,
            allow_unconverged,
        )
    return json.loads(text)


class CampaignResult:
    """A campaign run: its shot fits, group fits, failures and (with ``out``) the files written."""

    __slots__ = ("fits", "groups", "failures", "warnings", "summary", "files")

    def __init__(self, run: "_rangefit.CampaignRun") -> None:
        #: The shot fits, in path order.
        self.fits: List[FitResult] = [FitResult(f) for f in run.fits]
        #: The group fits, each as the dict of its ``<group>.group.json``.
        self.groups: List[Dict[str, Any]] = [json.loads(g) for g in run.groups]
        #: One line per shot or group that did not succeed.
        self.failures: List[str] = list(run.failures)
        #: Campaign-level warnings.
        self.warnings: List[str] = list(run.warnings)
        #: ``summary.json`` as a dict.
        self.summary: Dict[str, Any] = json.loads(run.summary)
        #: The files written into ``out``.
        self.files: List[str] = list(run.files)

    def __repr__(self) -> str:
        return (
            f"CampaignResult(fits={len(self.fits)}, groups={len(self.groups)}, "
            f"failures={len(self.failures)})"
        )


def campaign(
    path: PathLike,
    out: Optional[PathLike] = None,
    jobs: Optional[int] = None,
    report: bool = True,
) -> CampaignResult:
    """Run a campaign file as ``rangefit campaign`` on ``jobs`` threads (default: all cores).

    With ``out``, writes its data files (summary, fit results, ``database.csv`` …) and, with
    ``report``, the campaign report there. The GIL is released while it runs.
    """
    return CampaignResult(
        _rangefit.campaign(os.fspath(path), None if out is None else os.fspath(out), jobs, report)
    )


def flight(
    path: PathLike,
    out: Optional[PathLike] = None,
    samples: int = 0,
    seed: int = 0,
    jobs: Optional[int] = None,
    allow_unconverged: bool = False,
) -> Dict[str, Any]:
    """Fly a flight file as ``rangefit flight`` (docs/flight.md): its ``flight.json`` as a dict.

    ``samples`` (0, or at least 100) re-flies with the aerodynamic terms drawn from their
    covariance, seeded by ``seed`` (the same answer for every ``jobs``); with ``out``, writes
    ``flight.json``, ``flight.csv``, the figures and ``flight.pdf`` there. The GIL is released while
    it flies. An aerodynamic source that did not converge is refused unless ``allow_unconverged``
    (``--allow-unconverged``; the warnings record it).
    """
    text = _rangefit.flight(
        os.fspath(path), None if out is None else os.fspath(out), samples, seed, jobs,
        allow_unconverged,
    )
    return json.loads(text)
