"""The fault state machine of the controller's safety layer, described once for every backend (docs/controller.md,
the header's "Safety layer" and "Recovery"; the re-acquisition itself, eqs (46)-(47) and Sec. IV-A, is printed from
seca.derivation.controller.reacquisition_stage()).

The description is data: the status, health and reason codes (:data:`CODES`), the fields of the controller state
the machine keeps beside the derivation's (:data:`FIELDS`), and its actions as statements on them:

- :data:`INIT`, :data:`CLEAR_FAULT`: the value every field takes at initialization and when a latched fault is
  cleared;
- :data:`SAFE`: a sample of the safe state (the opening voltage -v_open for open_samples samples, then 0 V);
- :data:`REJECT`: a rejected sample (the last command held for fault_hold_samples samples, then the safe state,
  :data:`HOLD_RUNS_OUT`);
- :data:`LATCH`: a plausibility fault latching;
- :data:`HEALTH`: the health after a step, from the status, the reason and the latch;
- :data:`CONDITIONS`: the thresholds and tests (the jump test, the track of rejected samples and its completion,
  the plausibility of motion, the stroke limits) as terms and relations.

Each backend prints the statements in its own form (``backends/c/fault.py``: C statements on ``c->``;
``backends/numpy/fault.py``: masked NumPy assignments on ``st.``) and its template places them, so the C and the
NumPy controller cannot disagree on what an action does. The plausibility of motion (frozen encoder, stuck motor),
the track of rejected samples and the step are laid out in each template (their branches in C, their masks in
NumPy) around the printed conditions; the commit of a good sample and the order of the rejection reasons too.
"""

from __future__ import annotations

from dataclasses import dataclass

#: every enumeration of the safety layer, its members in the order of their values (0, 1, ...)
CODES: dict[str, tuple[str, ...]] = {
    "status": ("OK", "HOLDING", "OPEN", "REACQUIRED"),
    "health": ("OK", "DEGRADED", "FAULT"),
    "reason": ("NONE", "MEASUREMENT", "REFERENCE", "JUMP", "STATE", "STROKE", "FROZEN"),
}

#: what a field holds: ``real`` a quantity, ``count`` an unsigned counter (saturating at COUNTER_MAX; the latch is
#: one too), ``flag`` a truth value (C int, NumPy bool), ``status`` and ``reason`` a code of :data:`CODES`
KINDS = ("real", "count", "flag", "status", "reason")
#: counters saturate here (16-bit unsigned int)
COUNTER_MAX = 0xFFFF


@dataclass(frozen=True)
class Field:
    """A field of the controller state kept by the fault machine.

    ``backends``: the backends that keep it (the C controller alone counts refused mode changes; the NumPy one
    raises instead). ``named_in_numpy``: the NumPy code spells a reset of this code field by the code's name
    (``STATUS_OK``), not as the integer 0.
    """

    name: str
    kind: str
    backends: tuple[str, ...] = ("c", "numpy")
    named_in_numpy: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.name}: kind {self.kind!r} is not one of {KINDS}")


#: the fault machine's fields of the controller state, in the order of the C structure
FIELDS: dict[str, Field] = {field.name: field for field in (
    Field("theta_track", "real"),
    Field("v_track", "real"),
    Field("fault_count", "count"),
    Field("started", "flag"),
    Field("track_count", "count"),
    Field("status", "status", named_in_numpy=True),
    Field("reacquired_count", "count"),
    Field("mode_rejections", "count", backends=("c",)),
    Field("u_anchor", "real"),
    Field("still_count", "count"),
    Field("frozen_count", "count"),
    Field("open_count", "count"),
    Field("latched", "count"),
    Field("reason", "reason"),
    # a field of the derivation's state (seca.derivation.controller.STATE_FIELDS) that the machine writes
    Field("u_prev", "real"),
)}


@dataclass(frozen=True)
class Code:
    """A member of :data:`CODES`: ``Code("status", "OPEN")``."""

    enumeration: str
    member: str

    def __post_init__(self) -> None:
        if self.member not in CODES[self.enumeration]:
            raise ValueError(f"{self.enumeration}: no member {self.member!r}")

    @property
    def value(self) -> int:
        return CODES[self.enumeration].index(self.member)


@dataclass(frozen=True)
class Param:
    """A field of the parameters (``seca_params_t``), negated when ``negated``."""

    name: str
    negated: bool = False


@dataclass(frozen=True)
class Argument:
    """The argument of an action (the reason of a rejection)."""

    name: str


@dataclass(frozen=True)
class Compare:
    """``field op value``: a state field against a parameter, a code or the number 0."""

    field: str
    op: str
    value: Param | Code | int


#: what a field is set to: a code, a whole number (0 V, 0 counts, false; the latch 1), a parameter or an action's
#: argument
Value = Code | int | Param | Argument


@dataclass(frozen=True)
class Set:
    """``field = value``; ``notes`` the comment each backend prints after it (backend -> text)."""

    field: str
    value: Value
    notes: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Count:
    """``field + 1``, saturating at :data:`COUNTER_MAX`."""

    field: str


@dataclass(frozen=True)
class Choose:
    """``field = test ? then : otherwise``; ``local`` names the chosen value where a backend computes it first."""

    field: str
    local: str
    test: Compare
    then: Value
    otherwise: Value


Statement = Set | Count | Choose


def reset(*names: str) -> tuple[Set, ...]:
    """Each field at its rest value: 0, except a code at its first member (status OK, reason NONE)."""
    rest = {"status": Code("status", "OK"), "reason": Code("reason", "NONE")}
    return tuple(Set(name, rest.get(FIELDS[name].kind, 0)) for name in names)


#: seca_ctrl_init / the NumPy state: every field of the machine (after the derivation's state and estimates)
INIT: tuple[Set, ...] = reset(
    "theta_track", "v_track", "fault_count", "started", "track_count", "status", "reacquired_count",
    "mode_rejections", "u_anchor", "still_count", "frozen_count", "open_count", "latched", "reason")

#: seca_ctrl_clear_fault / Controller.clear_fault: the latch, the fault and plausibility counters, the held
#: command, status and reason; the next sample starts the controller from its angle (the estimates are kept)
CLEAR_FAULT: tuple[Set, ...] = reset(
    "latched", "fault_count", "open_count", "still_count", "frozen_count", "track_count", "started", "u_prev",
    "u_anchor", "status", "reason")

#: one sample of the safe state: the opening voltage -v_open for open_samples samples, then 0 V (status OPEN)
SAFE: tuple[Statement, ...] = (
    *reset("still_count", "frozen_count"),
    Count("open_count"),
    Choose("u_prev", "opening", Compare("open_count", "<=", Param("open_samples")), Param("v_open", negated=True), 0),
    Set("status", Code("status", "OPEN")),
)

#: a rejected sample: the state is kept, the plausibility of motion restarts, the fault is counted ...
REJECT: tuple[Statement, ...] = (
    Set("reason", Argument("reason")),
    Set("still_count", 0, notes=(("c", "the plausibility of motion restarts after the fault"),
                                 ("numpy", "the plausibility of motion restarts after it"))),
    *reset("frozen_count"),
    Count("fault_count"),
)
#: ... and when the hold has run out the sample is one of the safe state, else the last command is held
HOLD_RUNS_OUT = Compare("fault_count", ">", Param("fault_hold_samples"))
HOLDING = Set("status", Code("status", "HOLDING"))

#: a good sample found the motion implausible: the fault latches (the sample is then one of the safe state)
LATCH: tuple[Set, ...] = (Set("latched", 1), Set("reason", Code("reason", "FROZEN")))

#: the health after a step: the first member whose test holds (any of its comparisons), else the last one
HEALTH: tuple[tuple[str, tuple[Compare, ...]], ...] = (
    ("FAULT", (Compare("latched", "!=", 0), Compare("status", "==", Code("status", "OPEN")))),
    ("DEGRADED", (Compare("status", "!=", Code("status", "OK")), Compare("reason", "!=", Code("reason", "NONE")))),
    ("OK", ()),
)


@dataclass(frozen=True)
class StateOf:
    """A field of the controller state, as a term of a condition."""

    name: str


@dataclass(frozen=True)
class Local:
    """An argument or a local value of the step (``theta_m``, ``elapsed``, ``change``)."""

    name: str


@dataclass(frozen=True)
class Literal:
    """A number spelled by each backend (``c``, ``numpy``): the NumPy step compares some counts in float64."""

    c: str
    numpy: str


@dataclass(frozen=True)
class Abs:
    term: Term


@dataclass(frozen=True)
class Binary:
    """``left op right`` for op in + - * /."""

    op: str
    left: Term
    right: Term


@dataclass(frozen=True)
class Relation:
    """``left op right``; the number 0 on the right is the left field's zero."""

    op: str
    left: Term
    right: Term | int


@dataclass(frozen=True)
class Not:
    relation: Relation


@dataclass(frozen=True)
class AnyOf:
    relations: tuple[Relation, ...]


@dataclass(frozen=True)
class AllOf:
    relations: tuple[Relation, ...]


Term = StateOf | Param | Local | Literal | Abs | Binary
Condition = Relation | Not | AnyOf | AllOf

THETA_M = Local("theta_m")
CHANGE = Local("change")

#: the thresholds and tests of the machine, by name; each backend's template places them in its control flow
CONDITIONS: dict[str, Term | Condition] = {
    # the jump test of a finite sample: within jump_max per sample elapsed since the last good one
    "jump": Not(Relation("<=", Abs(Binary("-", THETA_M, StateOf("theta_prev"))),
                         Binary("*", Param("jump_max"), Local("elapsed")))),
    # the track of rejected samples: the change from its last sample, whether it extends the track, whether it
    # completes it (reacquire_samples long), the track's speed
    "change": Binary("-", THETA_M, StateOf("theta_track")),
    "extends": AllOf((Relation(">", StateOf("track_count"), 0), Relation("<=", Abs(CHANGE), Param("jump_max")))),
    "completes": Relation(">=", Binary("+", StateOf("track_count"), Literal("1U", "1.0")), Param("reacquire_samples")),
    "track_speed": Binary("/", CHANGE, Param("T_s")),
    # the plausibility of motion: the count changed (by half a count or more); else a rest starts (its first
    # sample) or goes on; the held voltage is away from the one chosen at rest by more than v_frozen and the
    # gear's friction band under the held load (hold_band_fraction of |u_anchor| + v_frozen), and for
    # frozen_samples samples: a frozen encoder or a stuck motor
    "moved": Relation(">=", Abs(Binary("-", THETA_M, StateOf("theta_prev"))),
                      Binary("/", Param("encoder_resolution"), Literal("2", "2"))),
    "rest_starts": Relation("==", StateOf("still_count"), 0),
    "away": Relation(">", Abs(Binary("-", StateOf("u_prev"), StateOf("u_anchor"))),
                     Binary("+", Param("v_frozen"), Binary("*", Param("hold_band_fraction"),
                                                           Binary("+", Abs(StateOf("u_anchor")), Param("v_frozen"))))),
    "frozen": Relation(">=", StateOf("frozen_count"), Param("frozen_samples")),
    # a good sample at or past a stroke limit
    "stroke": AnyOf((Relation(">=", THETA_M, Param("theta_m_max")), Relation("<=", THETA_M, Param("theta_m_min")))),
}


def fields_of(backend: str) -> dict[str, Field]:
    """The fields a backend keeps."""
    return {name: field for name, field in FIELDS.items() if backend in field.backends}


def for_backend(statements: tuple[Statement, ...], backend: str) -> tuple[Statement, ...]:
    """The statements on fields the backend keeps."""
    kept = fields_of(backend)
    return tuple(statement for statement in statements if statement.field in kept)


def note(statement: Statement, backend: str) -> str | None:
    """The comment a backend prints after the statement, if any."""
    return dict(getattr(statement, "notes", ())).get(backend)
