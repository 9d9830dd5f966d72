"""One declared parameter schema per report section (pydantic v2).

Every way to run a section (``icmpc run``, ``icmpc notebook``, the notebooks under papermill or
Jupyter, ``dvc repro`` and ``dvc exp run``) validates its parameters through the classes here:
types, ranges, the report's values as defaults and the meaning of each key. Unknown keys are
errors, and every error is one line (:class:`ParameterError`), e.g.
``horizon must be a positive integer, got -3``.

``params.yaml`` is read with YAML 1.2's number rule (:func:`load_yaml`), so ``1e-9`` and
``1e12`` are numbers, not strings.

Bounds. A physically absurd value (a start offset of 1e12 m, a speed of 1e9 m/s) is an error,
not a run: every length and position of a schema (offsets, start poses and errors, error
boxes, radii, sizes, amplitudes, wavelengths; the heading of a pose and other angles too) is
within :data:`LENGTH_MAX` = 1e3 (m, or rad), every speed (of the robot, of a reference, the
speed bounds) within :data:`SPEED_MAX` = 1e2 m/s, every turn rate (the turn-rate bounds and
authority, and the turn rate a reference reaches) within :data:`TURN_RATE_MAX` = 1e2 rad/s,
and the sampling time dt in (0, :data:`DT_MAX`] = (0, 10] s. These are far outside what a
two-wheel robot does; they are there so that a typo (an exponent too many) is one line, e.g.
``offset = [1000000000000.0, 0, 0] is beyond the bound |each entry| <= 1000 (m, m, rad):
choose entries within it``. ``icmpc params SECTION`` shows each field's bound.

Adding a section (e.g. ``ic_tracking``) is one class and one registry entry::

    class ICTracking(Shared):
        '''Tracking IC (Section ...).'''

        steps: int = pos_int(200, "closed-loop steps")
        ...

    SCHEMAS["ic_tracking"] = ICTracking   # or add it to the SCHEMAS literal below

``icmpc.sections.SECTIONS`` is the registry's keys, so the CLI and ``icmpc params`` pick the
new section up; the section module ``icmpc.sections.ic_tracking`` calls
``validate("ic_tracking", params)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Self

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .errors import IcmpcError

__all__ = [
    "DT_MAX",
    "LENGTH_MAX",
    "SCHEMAS",
    "SPEED_MAX",
    "TURN_RATE_MAX",
    "ParameterError",
    "Shared",
    "checked",
    "describe",
    "load_yaml",
    "merged",
    "parse_value",
    "read_params_file",
    "reference_beyond_bounds",
    "schema",
    "validate",
    "yaml12_numbers",
]


class ParameterError(IcmpcError, ValueError):
    """A section parameter is missing, unknown or out of range."""


#: the bound on lengths and positions [m] (and angles of a pose [rad]) in the schemas
LENGTH_MAX = 1e3
#: the bound on speeds [m/s] in the schemas
SPEED_MAX = 1e2
#: the bound on turn rates [rad/s] in the schemas
TURN_RATE_MAX = 1e2
#: the bound on the sampling time [s] in the schemas: dt in (0, DT_MAX]
DT_MAX = 10.0


# ------------------------------------------------------------------ YAML 1.2 numbers
class _Loader(yaml.SafeLoader):  # type: ignore[misc]
    """PyYAML's safe loader with YAML 1.2's float rule (``1e-9``, ``1e12``, ``.5``, ``-.inf``
    are numbers) and duplicate keys as errors."""


_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def _float(loader: _Loader, node: yaml.ScalarNode) -> float:
    return _float_text(str(loader.construct_scalar(node)))


def _float_text(text: str) -> float:
    text = text.lower()
    if text.endswith(".inf"):
        return -math.inf if text.startswith("-") else math.inf
    if text == ".nan":
        return math.nan
    return float(text)


_Loader.add_constructor("tag:yaml.org,2002:float", _float)


def _mapping_no_duplicates(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}: keep one of them", key_node.start_mark
            )
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor("tag:yaml.org,2002:map", _mapping_no_duplicates)


def load_yaml(text: str, source: str = "params.yaml") -> Any:
    """YAML text -> Python values (YAML 1.2 floats); a syntax error is one ParameterError
    line with the line and column."""
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        problem = (e.problem or e.context or "invalid YAML").replace("\n", " ")
        hint = " (YAML indents with spaces, not tabs)" if "\\t" in problem else ""
        raise ParameterError(f"{where}: invalid YAML: {problem}{hint}") from None
    except yaml.YAMLError as e:
        raise ParameterError(f"{source}: invalid YAML: {e}".replace("\n", " ")) from None


def yaml12_numbers(v: Any) -> Any:
    """Strings that are numbers by YAML 1.2's float rule (``"1e-9"``, as PyYAML's YAML 1.1
    loader gives them, e.g. papermill's ``-y``) -> float, inside lists and mappings too."""
    if isinstance(v, str) and _FLOAT_12.match(v) and not re.fullmatch(r"[-+]?[0-9]+", v):
        return _float_text(v)
    if isinstance(v, list):
        return [yaml12_numbers(x) for x in v]
    if isinstance(v, dict):
        return {k: yaml12_numbers(x) for k, x in v.items()}
    return v


def parse_value(text: str) -> Any:
    """A ``--set KEY=VALUE`` value, read as YAML (``30``, ``1e-9``, ``[1, 2]``, ``circle``)."""
    return load_yaml(text, source="value")


# ------------------------------------------------------------------ field constructors
def _field(default: Any, doc: str, expects: str, bound: str = "", **kw: Any) -> Any:
    """A schema field; ``bound`` (with ``{k}`` for the key, e.g. ``"0 < {k} <= 10 s"``)
    documents a range beyond the type, shown by ``icmpc params`` and in its error."""
    extra: dict[str, Any] = {"expects": expects}
    if bound:
        extra["bound"] = bound
    return Field(default, description=doc, json_schema_extra=extra, **kw)


def pos_int(default: int, doc: str) -> Any:
    """A positive integer (strict: 1.7, "3" and True are errors)."""
    return _field(default, doc, "a positive integer", strict=True, gt=0)


def nonneg_int(default: int, doc: str) -> Any:
    """A non-negative integer (strict)."""
    return _field(default, doc, "a non-negative integer", strict=True, ge=0)


def pos_float(default: float, doc: str, at_most: float | None = None, unit: str = "") -> Any:
    """A positive finite number (at most ``at_most`` [``unit``], if given)."""
    if at_most is None:
        return _field(default, doc, "a positive number", strict=True, gt=0, allow_inf_nan=False)
    return _field(
        default,
        doc,
        "a positive number",
        f"0 < {{k}} <= {at_most:g} {unit}".rstrip(),
        strict=True,
        gt=0,
        le=at_most,
        allow_inf_nan=False,
    )


def finite_float(default: float, doc: str, within: float | None = None, unit: str = "") -> Any:
    """A finite number (of magnitude at most ``within`` [``unit``], if given)."""
    if within is None:
        return _field(default, doc, "a finite number", strict=True, allow_inf_nan=False)
    return _field(
        default,
        doc,
        "a finite number",
        f"|{{k}}| <= {within:g} {unit}".rstrip(),
        strict=True,
        ge=-within,
        le=within,
        allow_inf_nan=False,
    )


def _speed(default: float, doc: str) -> Any:
    return pos_float(default, doc, SPEED_MAX, "m/s")


def _length(default: float, doc: str) -> Any:
    return pos_float(default, doc, LENGTH_MAX, "m")


def _dt(default: float, doc: str) -> Any:
    return pos_float(default, doc, DT_MAX, "s")


def _bad(msg: str) -> PydanticCustomError:
    return PydanticCustomError("icmpc", "{msg}", {"msg": msg})


def _numbers(v: Any, what: str) -> np.ndarray:
    if isinstance(v, str | bytes | bool | Mapping) or v is None:
        raise _bad(f"must be {what}, got {v!r}")
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise _bad(f"must be {what}, got {v!r}") from None
    flat = np.asarray(v, dtype=object).reshape(-1) if a.ndim else [v]
    if any(isinstance(x, bool | str) for x in flat):
        raise _bad(f"must be {what}, got {v!r}")
    return a


def vector(
    n: int, within: float | None = None, units: str = ""
) -> Callable[[Any], tuple[float, ...]]:
    """Validator: a list of ``n`` finite numbers -> tuple; with ``within``, each of magnitude
    at most ``within`` (``units`` name them in the error, e.g. ``"m, m, rad"``)."""
    what = f"a list of {n} finite numbers"

    def check(v: Any) -> tuple[float, ...]:
        a = _numbers(v, what)
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise _bad(f"must be {what}, got {v!r}")
        if within is not None and np.any(np.abs(a) > within):
            raise _bad(
                f"= {v!r} is beyond the bound {_vector_bound(within, units)}: choose entries "
                "within it"
            )
        return tuple(float(x) for x in a)

    return check


def _vector_bound(within: float, units: str) -> str:
    return f"|each entry| <= {within:g}" + (f" ({units})" if units else "")


def matrix(n: int, semi: bool) -> Callable[[Any], tuple[tuple[float, ...], ...]]:
    """Validator: a symmetric positive (semi)definite n x n matrix given as a number (times I),
    a list (the diagonal) or the matrix -> tuple of rows."""
    what = f"a number, a list of {n} (the diagonal) or a {n}x{n} matrix"

    def check(v: Any) -> tuple[tuple[float, ...], ...]:
        M = _numbers(v, what)
        if M.ndim == 0:
            M = M * np.eye(n)
        elif M.ndim == 1 and M.shape == (n,):
            M = np.diag(M)
        if M.shape != (n, n) or not np.all(np.isfinite(M)):
            raise _bad(f"must be {what} of finite numbers, got {v!r}")
        scale = max(float(np.max(np.abs(M))), 1e-300)
        if not np.allclose(M, M.T, rtol=0.0, atol=1e-12 * scale):
            raise _bad(f"must be symmetric, got {v!r}")
        lam = float(np.min(np.linalg.eigvalsh(M)))
        if semi and lam < -1e-12 * scale:
            raise _bad(f"must be positive semidefinite; its smallest eigenvalue is {lam:.3g}")
        if not semi and lam <= 1e-12 * scale:
            raise _bad(f"must be positive definite; its smallest eigenvalue is {lam:.3g}")
        return tuple(tuple(float(x) for x in row) for row in M)

    return check


def vec_field(
    n: int, default: list[float], doc: str, within: float | None = None, units: str = ""
) -> Any:
    bound = "" if within is None else _vector_bound(within, units)
    return _field(tuple(default), doc, f"a list of {n} finite numbers", bound)


def mat_field(default: Any, doc: str, n: int) -> Any:
    return _field(default, doc, f"a number, a list of {n} (the diagonal) or a {n}x{n} matrix")


#: the bounds of the references' parameters (the rest, e.g. a period, only positive)
_REF_BOUNDS = {
    "radius": (LENGTH_MAX, "m"),
    "size": (LENGTH_MAX, "m"),
    "amplitude": (LENGTH_MAX, "m"),
    "wavelength": (LENGTH_MAX, "m"),
    "speed": (SPEED_MAX, "m/s"),
    "heading": (LENGTH_MAX, "rad"),
    "phase": (LENGTH_MAX, "rad"),
}


_REF_BOUND_TEXT = (
    f"lengths <= {LENGTH_MAX:g} m, speed <= {SPEED_MAX:g} m/s, and the reference's v_r <= "
    f"{SPEED_MAX:g} m/s, |omega_r| <= {TURN_RATE_MAX:g} rad/s"
)


def _ref_params(v: Any) -> dict[str, float]:
    what = "a mapping of reference parameters to numbers, e.g. {radius: 2.0, speed: 0.5}"
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise _bad(f"must be {what}, got {v!r}")
    out = {}
    for k, x in v.items():
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise _bad(f"must be {what}; {k!r} is {x!r}")
        if str(k) in _REF_BOUNDS and abs(x) > _REF_BOUNDS[str(k)][0]:
            b, unit = _REF_BOUNDS[str(k)]
            raise _bad(
                f"has {k} = {x!r}, beyond the bound |{k}| <= {b:g} {unit}: choose a value within it"
            )
        out[str(k)] = float(x)
    return out


def reference_beyond_bounds(reference: Any) -> str:
    """Why a reference's speed or turn rate is beyond the schemas' bounds (:data:`SPEED_MAX`,
    :data:`TURN_RATE_MAX`), or "" (from :func:`icmpc.models.reference_range`, coarsely
    sampled: 2,001 samples suffice to tell an absurd value from a physical one)."""
    from .models import reference_range

    rr = reference_range(reference, samples=2001)
    turn = max(abs(rr.omega_min), abs(rr.omega_max))
    if rr.v_max > SPEED_MAX:
        return (
            f"{reference!r} reaches a speed of {rr.v_max:.4g} m/s, beyond the bound "
            f"v_r <= {SPEED_MAX:g} m/s: choose a slower reference"
        )
    if turn > TURN_RATE_MAX:
        return (
            f"{reference!r} reaches a turn rate of {turn:.4g} rad/s, beyond the bound "
            f"|omega_r| <= {TURN_RATE_MAX:g} rad/s: choose wider turns or a lower speed"
        )
    return ""


Matrix = tuple[tuple[float, ...], ...]
Vec2 = Annotated[tuple[float, ...], BeforeValidator(vector(2))]
Vec3 = Annotated[tuple[float, ...], BeforeValidator(vector(3))]
#: a start pose or offset [x, y, theta], an error box [m, m, rad]
Pose3 = Annotated[tuple[float, ...], BeforeValidator(vector(3, LENGTH_MAX, "m, m, rad"))]
#: input bounds [v, omega]
Inputs2 = Annotated[tuple[float, ...], BeforeValidator(vector(2, SPEED_MAX, "m/s, rad/s"))]
#: speed bounds [v_min, v_max]
Speeds2 = Annotated[tuple[float, ...], BeforeValidator(vector(2, SPEED_MAX, "m/s"))]
PSD2 = Annotated[Matrix, BeforeValidator(matrix(2, semi=True))]
PSD3 = Annotated[Matrix, BeforeValidator(matrix(3, semi=True))]
PD1 = Annotated[Matrix, BeforeValidator(matrix(1, semi=False))]
PD2 = Annotated[Matrix, BeforeValidator(matrix(2, semi=False))]
RefParams = Annotated[dict[str, float], BeforeValidator(_ref_params)]


# ------------------------------------------------------------------ the schemas
class _Section(BaseModel):
    """Base of every section schema: frozen, unknown keys forbidden, strict types (numpy
    scalars from a notebook count as the Python number they hold)."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _numpy_scalars(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            return {k: v.item() if isinstance(v, np.generic) else v for k, v in data.items()}
        return data


class Shared(_Section):
    """The ``shared`` keys of params.yaml: they go to every section."""

    dt: float = _dt(0.1, "sampling time [s] (the seed never gives it; see icmpc.models)")
    x_max: float = pos_float(
        5.0, "state bound: |x_i| <= x_max [m, rad] (Section 1.2.2)", LENGTH_MAX, "m (or rad)"
    )
    u_max: float = pos_float(
        1.0, "input bound: |u| <= u_max [rad/s] (the turn rate)", TURN_RATE_MAX, "rad/s"
    )

    def check_x0(self, x0: Any, what: str = "x0") -> None:
        e = np.asarray(x0, dtype=float)
        if not np.all(np.abs(e) <= self.x_max):
            raise ValueError(
                f"{what} = {e.round(4).tolist()} is outside X = {{|x_i| <= {self.x_max}}}: "
                f"choose a start with |x_i| <= {self.x_max}"
            )


class _IC(Shared):
    N: int = pos_int(60, "C_N's number of steps N (Algorithm 4)")
    steps: int = pos_int(150, "closed-loop steps")
    Q: PSD2 = mat_field([1.0, 1.0], "LQR state weight (PSD; the report does not give it)", 2)
    R: PD1 = mat_field(1.0, "LQR input weight (positive definite)", 1)


class NominalIC(_IC):
    """Section 1.2: nominal interpolation control (Algorithm 1) of the error model (1.5)."""

    v: float = _speed(1.0, "the robot's speed [m/s] in the error model (1.5)")
    x0: Vec2 = vec_field(2, [-5.0, 4.2], "start error [y, theta] (the report's x0)")

    @model_validator(mode="after")
    def _start(self) -> Self:
        self.check_x0(self.x0)
        return self


class RobustIC(_IC):
    """Section 1.3: robust IC with the speed uncertain in [v_min, v_max] (eq. (1.11))."""

    v_min: float = _speed(0.8, "lowest speed [m/s]")
    v_max: float = _speed(1.0, "highest speed [m/s]")
    x0: Vec2 = vec_field(2, [-5.0, 4.0], "start error [y, theta]")
    seed: int = nonneg_int(0, "seed of the random speed sequence inside [v_min, v_max]")

    @model_validator(mode="after")
    def _range(self) -> Self:
        if self.v_min > self.v_max:
            raise ValueError(
                f"need v_min <= v_max, got v_min = {self.v_min} > v_max = {self.v_max}"
            )
        self.check_x0(self.x0)
        return self


class ImprovedIC(_IC):
    """Section 1.4: improved IC (Algorithm 2) tracking a straight line."""

    v: float = _speed(1.0, "the reference's speed [m/s]")
    variant: Literal["lifted", "minkowski"] = _field(
        "lifted", "lifted: (1.20)-(1.21); minkowski: (1.22)", "one of ['lifted', 'minkowski']"
    )
    pose0: Pose3 = vec_field(
        3, [0.0, -4.5, 2.5], "start pose [x, y, theta]", LENGTH_MAX, "m, m, rad"
    )
    heading: float = finite_float(
        0.0, "the line's direction [rad] (0: the x axis)", LENGTH_MAX, "rad"
    )

    @model_validator(mode="after")
    def _start(self) -> Self:
        from .models import line_error

        e0 = line_error(self.pose0, (0.0, 0.0), self.heading)
        self.check_x0(e0, f"the error of the start pose0 = {list(self.pose0)}")
        return self


REFERENCES = ("circle", "figure_eight", "sinusoid", "straight_line")


class _MPC(_Section):
    dt: float = _dt(0.1, "sampling time [s]")
    x_max: float = pos_float(
        5.0, "shared state bound (not used by the MPC sections)", LENGTH_MAX, "m (or rad)"
    )
    u_max: Inputs2 = vec_field(
        2, [2.0, 1.5], "input upper bound [v, omega]", SPEED_MAX, "m/s, rad/s"
    )
    horizon: int = pos_int(20, "prediction horizon N [steps]")
    steps: int = pos_int(400, "closed-loop steps")
    Q: PSD3 = mat_field([1.0, 1.0, 0.5], "state weight on [e_x, e_y, e_theta] (PSD)", 3)
    R: PD2 = mat_field([0.1, 0.1], "input weight on [v, omega] (positive definite)", 2)
    u_min: Inputs2 = vec_field(
        2, [0.0, -1.5], "input lower bound [v, omega]", SPEED_MAX, "m/s, rad/s"
    )
    offset: Pose3 = vec_field(
        3, [0.4, -0.3, 0.2], "start pose minus the reference's first", LENGTH_MAX, "m, m, rad"
    )
    reference: Literal["circle", "figure_eight", "sinusoid", "straight_line"] = _field(
        "circle", "the reference trajectory (icmpc.references)", f"one of {list(REFERENCES)}"
    )
    reference_params: RefParams = _field(
        {"radius": 2.0, "speed": 0.5},
        "the reference's parameters (keyword arguments of icmpc.references)",
        "a mapping of names to numbers",
        _REF_BOUND_TEXT,
    )
    on_infeasible: Literal["raise", "freeze"] = _field(
        "raise", "raise: stop; freeze: hold the reference", "one of ['raise', 'freeze']"
    )

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        lo, hi = np.array(self.u_min), np.array(self.u_max)
        if not np.all(lo <= hi):
            raise ValueError(
                f"need u_min <= u_max, got u_min = {list(self.u_min)} and u_max = "
                f"{list(self.u_max)}"
            )
        import dataclasses

        from .references import Circle, FigureEight, Sinusoid, StraightLine, make_reference

        kinds: dict[str, Any] = {
            "circle": Circle,
            "figure_eight": FigureEight,
            "sinusoid": Sinusoid,
            "straight_line": StraightLine,
        }
        names = [f.name for f in dataclasses.fields(kinds[self.reference])]
        for k in self.reference_params:
            if k not in names:
                raise ValueError(
                    f"reference_params: {self.reference} has no parameter {k!r}; "
                    f"its parameters are {names}"
                )
        try:
            ref = make_reference(self.reference, **self.reference_params)
        except IcmpcError as e:
            raise ValueError(f"reference_params: {e}") from None
        beyond = reference_beyond_bounds(ref)
        if beyond:
            raise ValueError(f"reference_params: {beyond}")
        return self


class MPC1(_MPC):
    """Section 2.3, MPC1: the model (2.4) frozen at the current reference point."""


class MPC2(_MPC):
    """Section 2.3, MPC2: the model (2.4) along the reference (time-varying)."""

    reference: Literal["circle", "figure_eight", "sinusoid", "straight_line"] = _field(
        "figure_eight", "the reference trajectory (icmpc.references)", f"one of {list(REFERENCES)}"
    )
    reference_params: RefParams = _field(
        {"size": 2.0, "period": 40.0},
        "the reference's parameters (keyword arguments of icmpc.references)",
        "a mapping of names to numbers",
        _REF_BOUND_TEXT,
    )


class TrackingReference(_Section):
    """One reference of the tracking IC and its design box."""

    e_max: Pose3 = vec_field(
        3, [1.0, 1.0, 1.0], "error box |e_i| <= e_max [m, m, rad]", LENGTH_MAX, "m, m, rad"
    )
    omega_delta: float = pos_float(
        0.5,
        "turn-rate authority [rad/s]: omega within the reference's range +- delta",
        TURN_RATE_MAX,
        "rad/s",
    )

    @model_validator(mode="after")
    def _heading_below_half_pi(self) -> Self:
        if not self.e_max[2] < math.pi / 2 or min(self.e_max) <= 0:
            raise ValueError(
                f"e_max must be positive with a heading bound below pi/2, got {list(self.e_max)}"
            )
        return self


class TrackingLine(TrackingReference):
    speed: float = _speed(1.0, "the line's speed v_r [m/s]")


class TrackingCircle(TrackingReference):
    radius: float = _length(2.0, "radius [m]")
    speed: float = _speed(0.5, "speed v_r [m/s]")

    @model_validator(mode="after")
    def _turn_rate(self) -> Self:
        from .references import Circle

        beyond = reference_beyond_bounds(Circle(radius=self.radius, speed=self.speed))
        if beyond:
            raise ValueError(beyond)
        return self


class TrackingEight(TrackingReference):
    size: float = _length(2.0, "size a of the lemniscate [m]")
    period: float = pos_float(40.0, "period [s]")

    @model_validator(mode="after")
    def _speed_and_turn_rate(self) -> Self:
        from .references import FigureEight

        beyond = reference_beyond_bounds(FigureEight(size=self.size, period=self.period))
        if beyond:
            raise ValueError(beyond)
        return self


class _TrackingDesign(Shared):
    """What the tracking IC and the comparison share: the design of each reference."""

    N: int = pos_int(20, "steps of the inner-approximated robust C_N")
    directions: int = pos_int(150, "support directions per step of the inner C_k (>= 6)")
    Q: Vec3 = vec_field(3, [1.0, 1.0, 0.5], "LQR state weights (diagonal) on e1, e2, e3")
    R: Vec2 = vec_field(2, [0.1, 0.1], "LQR input weights (diagonal) on u1, u2")
    v_bounds: Speeds2 = vec_field(2, [0.0, 2.0], "the robot's speed bounds [m/s]", SPEED_MAX, "m/s")
    line: TrackingLine = _field(TrackingLine(), "the straight line", "a mapping")
    circle: TrackingCircle = _field(TrackingCircle(), "the circle", "a mapping")
    figure_eight: TrackingEight = _field(
        TrackingEight(e_max=(0.5, 0.5, 0.5), omega_delta=0.2), "the figure eight", "a mapping"
    )

    @model_validator(mode="after")
    def _design_checks(self) -> Self:
        if min(self.Q) < 0 or min(self.R) <= 0:
            raise ValueError(
                f"Q must be >= 0 and R > 0 (diagonals), got Q = {list(self.Q)}, R = {list(self.R)}"
            )
        if self.directions < 6:
            raise ValueError(f"directions must be at least 6 (2n), got {self.directions}")
        if not self.v_bounds[0] < self.v_bounds[1]:
            raise ValueError(
                f"v_bounds must be [v_min, v_max] with v_min < v_max, got {list(self.v_bounds)}"
            )
        return self


class ICTracking(_TrackingDesign):
    """The tracking IC: robust IC on the robot-frame error with both inputs (issue 7)."""

    steps: int = pos_int(300, "closed-loop steps per reference")
    start_gauge: float = pos_float(
        0.9, "start error: this fraction of the vertex of C_N farthest out of Omega (<= 1)"
    )

    @model_validator(mode="after")
    def _checks(self) -> Self:
        if self.start_gauge > 1:
            raise ValueError(f"start_gauge must be in (0, 1], got {self.start_gauge}")
        return self


class SeedTask(_Section):
    """The seed's own 2-D problem in the study: the straight-line error at a fixed speed."""

    v: float = _speed(1.0, "the fixed speed [m/s]")
    Q: Vec2 = vec_field(2, [1.0, 1.0], "state weights (diagonal) on lateral and heading error")
    R: float = pos_float(1.0, "input weight on the turn rate")


class OriginalSetup(_Section):
    """The original report's comparison, kept as a row: improved IC (fixed speed, C_N with
    N steps) against MPC1 (free speed, its own horizon, no terminal ingredients)."""

    N: int = pos_int(10, "IC: C_N's number of steps")
    horizon: int = pos_int(20, "MPC1: prediction horizon [steps]")
    pose0: Pose3 = vec_field(
        3, [0.0, -4.5, 2.5], "start pose [x, y, theta]", LENGTH_MAX, "m, m, rad"
    )
    q_lateral: float = pos_float(1.0, "weight on the lateral error")
    q_heading: float = pos_float(1.0, "weight on the heading error")
    r_omega: float = pos_float(1.0, "weight on the turn rate")


class PairSinusoid(TrackingReference):
    """The sinusoid of the MPC1-against-MPC2 pairs, with its design box."""

    speed: float = _speed(0.5, "speed along x [m/s]")
    amplitude: float = _length(1.0, "amplitude A [m]")
    wavelength: float = _length(10.0, "wavelength [m]")

    @model_validator(mode="after")
    def _speed_and_turn_rate(self) -> Self:
        from .references import Sinusoid

        beyond = reference_beyond_bounds(Sinusoid(self.speed, self.amplitude, self.wavelength))
        if beyond:
            raise ValueError(beyond)
        return self


class PairVaryingCircle(TrackingReference):
    """The circle of varying speed of the MPC1-against-MPC2 pairs, with its design box."""

    radius: float = _length(2.0, "radius [m]")
    speed: float = _speed(0.5, "mean speed [m/s]")
    speed_amplitude: float = _speed(0.1, "amplitude of the speed's sine [m/s] (< speed)")
    speed_period: float = pos_float(20.0, "period of the speed's sine [s]")

    @model_validator(mode="after")
    def _speed_and_turn_rate(self) -> Self:
        from .references import VaryingSpeedCircle

        if not self.speed_amplitude < self.speed:
            raise ValueError(
                f"speed_amplitude must be below speed (the speed must stay positive), got "
                f"{self.speed_amplitude} against speed {self.speed}"
            )
        beyond = reference_beyond_bounds(
            VaryingSpeedCircle(self.radius, self.speed, self.speed_amplitude, self.speed_period)
        )
        if beyond:
            raise ValueError(beyond)
        return self


class MPCPairs(_Section):
    """MPC1 against MPC2 where they differ (issue 16, item 5): the figure eight of the study,
    a sinusoid and a circle of varying speed in the robot frame, and the original's
    world-frame MPC on the circle and the figure eight, from the same starts for both."""

    starts: int = pos_int(300, "iid uniform starts per reference (the same for MPC1 and MPC2)")
    seed: int = nonneg_int(1, "the random seed of the pairs' starts")
    sinusoid: PairSinusoid = _field(PairSinusoid(), "the sinusoid", "a mapping")
    varying_speed_circle: PairVaryingCircle = _field(
        PairVaryingCircle(), "the circle of varying speed", "a mapping"
    )
    world_offset: Pose3 = vec_field(
        3,
        [1.0, 1.0, 1.0],
        "world frame: starts uniform within +- this offset from the reference's first pose",
        LENGTH_MAX,
        "m, m, rad",
    )
    world_omega_max: float = pos_float(
        1.5, "world frame: the turn-rate bound |omega| <= this [rad/s]", TURN_RATE_MAX, "rad/s"
    )


class Comparison(_TrackingDesign):
    """The fair IC-versus-MPC study (issue 8): IC, MPC1 and MPC2 on the same model, sets,
    weights, N and starts, on every reference and on the seed's 2-D problem, plus the
    original report's own set-up."""

    steps: int = pos_int(150, "closed-loop steps per start")
    grid: int = pos_int(
        10, "cells per axis of each region-of-attraction slice, one start at each centre (>= 2)"
    )
    converge_tol: float = pos_float(0.01, "a loop converges when its final |e| is at most this")
    volume_starts: int = pos_int(
        1000,
        "iid uniform starts per task in the box X for the region-of-attraction volumes (each "
        "controller from the same starts; 10000 and more for tighter intervals)",
    )
    volume_seed: int = nonneg_int(0, "the random seed of the uniform starts")
    batch_starts: int = pos_int(
        100_000,
        "iid uniform starts per task for the explicit IC's region-of-attraction volume, run "
        "as batch closed loops (icmpc.batch; 10^6 take about half a minute per task)",
    )
    tube_volume_lps: int = pos_int(
        300,
        "support LPs per task for the bounds on the tube MPC's feasible-set volume (an inner "
        "and an outer polytope; about 0.03 s each, the interval narrows as they grow)",
    )
    timing_states: int = pos_int(
        200,
        "states per task (in C_N, outside Omega) on which every controller's step is timed "
        "side by side",
    )
    pairs: MPCPairs = _field(MPCPairs(), "MPC1 against MPC2 where they differ", "a mapping")
    seed: SeedTask = _field(SeedTask(), "the seed's 2-D problem", "a mapping")
    original: OriginalSetup = _field(OriginalSetup(), "the original's set-up", "a mapping")
    scheduler: str = _field(
        "", 'a Dask scheduler address (tcp://host:8786); "" starts a local cluster', "a string"
    )
    workers: int = nonneg_int(0, "workers of the local cluster (0: one per core)")

    @model_validator(mode="after")
    def _checks(self) -> Self:
        if self.grid < 2:
            raise ValueError(f"grid must be at least 2, got {self.grid}")
        if self.tube_volume_lps < 6:
            raise ValueError(
                f"tube_volume_lps must be at least 6 (plus and minus each axis), got "
                f"{self.tube_volume_lps}"
            )
        if self.scheduler and not re.fullmatch(r"[a-z]+://\S+|[\w.\-]+:\d+", self.scheduler):
            raise ValueError(
                f'scheduler must be a Dask scheduler address such as tcp://host:8786 (or "" '
                f"for a local cluster), got {self.scheduler!r}"
            )
        return self


SCHEMAS: dict[str, type[_Section]] = {
    "nominal_ic": NominalIC,
    "robust_ic": RobustIC,
    "improved_ic": ImprovedIC,
    "mpc1": MPC1,
    "mpc2": MPC2,
    "comparison": Comparison,
    "ic_tracking": ICTracking,
}


# ------------------------------------------------------------------ validation
def _expects(cls: type[BaseModel], key: str) -> str:
    f = cls.model_fields.get(key)
    extra = f.json_schema_extra if f is not None else None
    return str(extra.get("expects", "valid")) if isinstance(extra, dict) else "valid"


def _bound(cls: type[BaseModel], key: str, where: str) -> str:
    """The field's documented bound with the key filled in ("" if it has none)."""
    f = cls.model_fields.get(key)
    extra = f.json_schema_extra if f is not None else None
    text = str(extra.get("bound", "")) if isinstance(extra, dict) else ""
    return text.replace("{k}", where)


_BOUND_KINDS = ("less_than_equal", "greater_than_equal")


def _beyond(where: str, value: Any, bound: str) -> str:
    return f"{where} = {value!r} is beyond the bound {bound}: choose a value within it"


def _one_line(section: str, cls: type[BaseModel], e: ValidationError) -> str:
    err = e.errors(include_url=False)[0]
    loc = [str(x) for x in err["loc"]]
    key = loc[0] if loc else ""
    kind = err["type"]
    sub = cls.model_fields[key].annotation if key in cls.model_fields else None
    if len(loc) >= 1 and isinstance(sub, type) and issubclass(sub, BaseModel):
        # an error inside a nested mapping (e.g. ic_tracking's line): name the path
        inner = loc[1] if len(loc) > 1 else ""
        where = f"{key}.{inner}" if inner else key
        if kind == "extra_forbidden":
            return f"unknown key {where!r} in {key}; known: {sorted(sub.model_fields)}"
        if kind == "value_error":
            return f"{where}: {err['ctx']['error']}"
        if kind == "icmpc":
            return f"{where} {err['ctx']['msg']}"
        if inner and kind in _BOUND_KINDS and _bound(sub, inner, where):
            return _beyond(where, err["input"], _bound(sub, inner, where))
        if inner:
            return f"{where} must be {_expects(sub, inner)}, got {err['input']!r}"
    if kind == "extra_forbidden":
        return (
            f"unknown parameter {key!r} for section {section!r}; known: {sorted(cls.model_fields)}"
        )
    if kind == "value_error" and not loc:
        return str(err["ctx"]["error"])
    if kind == "icmpc":
        return f"{key} {err['ctx']['msg']}"
    if kind in _BOUND_KINDS and _bound(cls, key, key):
        return _beyond(key, err["input"], _bound(cls, key, key))
    return f"{key} must be {_expects(cls, key)}, got {err['input']!r}"


def schema(section: str) -> type[_Section]:
    """The schema class of ``section``."""
    if section not in SCHEMAS:
        raise ParameterError(f"unknown section {section!r}; sections are {list(SCHEMAS)}")
    return SCHEMAS[section]


def validate(section: str, params: Mapping[str, Any]) -> Any:
    """The section's parameters checked and typed (a frozen pydantic model); every key is
    required (params.yaml is the record of a run), unknown keys are errors. Raises a one-line
    :class:`ParameterError`."""
    cls = schema(section)
    if not isinstance(params, Mapping):
        raise ParameterError(f"the parameters of {section!r} must be a mapping, got {params!r}")
    missing = [k for k in cls.model_fields if k not in params]
    unknown = [k for k in params if k not in cls.model_fields]
    if unknown:
        raise ParameterError(
            f"unknown parameter {unknown[0]!r} for section {section!r}; "
            f"known: {sorted(cls.model_fields)}"
        )
    if missing:
        k = missing[0]
        raise ParameterError(
            f"missing parameter {k!r} for section {section!r}: add it to params.yaml "
            f"(e.g. {k}: {_yaml_default(cls, k)})"
        )
    try:
        return cls.model_validate(dict(params))
    except ValidationError as e:
        raise ParameterError(_one_line(section, cls, e)) from None


def checked(section: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`validate`, as a dict with the vectors and matrices as float arrays (what the
    section modules compute with)."""
    model = validate(section, params)
    return {
        k: np.array(v, dtype=float) if isinstance(v, tuple) else v
        for k, v in model.model_dump().items()
    }


def _yaml_default(cls: type[BaseModel], key: str) -> str:
    d = cls.model_fields[key].default
    if isinstance(d, BaseModel):  # a nested mapping (e.g. ic_tracking's references)
        d = d.model_dump()
    return _flow(_plain(d))


def _plain(v: Any) -> Any:
    """Tuples as lists, recursively (what YAML shows)."""
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def _flow(v: Any) -> str:
    """A value as one line of YAML."""
    text = str(yaml.safe_dump(v, default_flow_style=True, width=1000))
    return text.strip().removesuffix("...").strip()


def describe(section: str, current: Mapping[str, Any] | None = None) -> str:
    """A table of the section's parameters: name, expected type and range, default, the value
    in params.yaml (``current``) and the meaning."""
    cls = schema(section)
    rows = []
    for k, f in cls.model_fields.items():
        bound = _bound(cls, k, k)
        row = [k, _expects(cls, k) + (f", {bound}" if bound else ""), _yaml_default(cls, k)]
        if current is not None:
            v = current.get(k, "(missing)")
            row.append(_flow(v))
        row.append(f.description or "")
        rows.append(row)
    head = ["name", "expects", "default"] + (["params.yaml"] if current is not None else [])
    head.append("meaning")
    widths = [max(len(r[i]) for r in [*rows, head]) for i in range(len(head) - 1)]
    lines = [f"{section}: {(cls.__doc__ or '').strip().splitlines()[0]}"]
    for r in [head, *rows]:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=False)) + "  " + r[-1])
    return "\n".join(lines)


def read_params_file(path: str | Path) -> dict[str, Any]:
    """params.yaml as a mapping of sections (one-line errors for a missing file, bad YAML or a
    top level that is not a mapping)."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"parameter file {p} not found (run from the repository root)")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ParameterError(f"cannot read {p}: {e}") from None
    data = load_yaml(text, str(p))
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ParameterError(
            f"{p} must be a mapping of sections (shared, nominal_ic, ...), got {type(data).__name__}"
        )
    return data


def merged(
    section: str,
    data: Mapping[str, Any],
    source: str = "params.yaml",
) -> dict[str, Any]:
    """``shared`` merged with the section's keys of a parsed params file."""
    schema(section)
    if section not in data:
        raise ParameterError(f"{source} has no section {section!r}: add it (see icmpc params)")
    out: dict[str, Any] = {}
    for name in ("shared", section):
        if name not in data:
            raise ParameterError(f"{source} has no section {name!r}: add it (see icmpc params)")
        block = data[name]
        if not isinstance(block, dict):
            raise ParameterError(
                f"{source}: section {name!r} must be a mapping of keys to values, got {block!r}"
            )
        out.update(block)
    return out
