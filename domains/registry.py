"""The domain plugin contract, the registry of installed domains, and the problem document.

A problem is data: a JSON document naming the domain it belongs to, the scene (validated by that
domain's own pydantic model), the initial facts the scene does not imply, the goal, and, when
generated, the family / split / seed.  Stream implementations always come from the installed
domain named by ``domain``, never from the document (paper, Section "Background: PDDL and
PDDLStream": the planner sees a domain only through its PDDL, its stream declarations and its
samplers).

A domain is a ``DomainPlugin``.  It checks a document once (``check``: the envelope's scene and
facts against the domain, into a ``CheckedDocument`` that carries the parsed scene), and every
other hook takes that checked document: ``build`` (the planner's input), ``solution_to_json``,
``validate`` (replay a plan, a ``Verdict`` naming the first violation), ``draw`` (a plain-data
``Drawing`` for a 3-D view, whose model files ``drawing_models`` lists; ``bodies_of_stream``,
``ghosts_of_stream`` and ``moved_by_action`` say what a run's events mean in that view,
``plan_motion`` and ``held_pose`` how a solved plan plays back in it), ``encode`` (the
policy's ``GraphEncoding``) and ``summarize`` (a ``ProblemSummary``: object counts and the goal
in words, for a list of problems); a domain from a paper may carry the paper's solve rates on
its families (``reference``, a ``ReferenceTable``) for an evaluation's report.  A problem
editor learns the domain from data alone (``describe``): the JSON schema of its scene model, its
goal predicates with their parameter types, where the objects of each type are in a scene
(``ObjectSource``), an empty scene (``new_scene``) and, where the domain can place an object on
a support (``place``), which objects it places on what (``Placement``); a 3-D view poses an
object by dragging it (``place_at``: the object at a point, on the support under it).  A hook a domain
does not offer raises ``UnsupportedHook`` ("domain 'x' has no plan validator").  The CLI, the
server and the benchmarks find domains by name through ``DOMAINS`` / ``get_domain``; each
plugin module is imported when first chosen, so choosing a 2-D domain does not load pybullet.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from types import MappingProxyType
from typing import Any, Generic, Literal, TypeVar, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from lazytamp.domains.hooks import Drawing, GraphEncoding, Quat, Vec3
from lazytamp.domains.view import Ghost, Move, PlanMotion
from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.policy.graph import StateEncoder
from lazytamp.planner.registry import Registry
from lazytamp.planner.structs import LazyResult, PDDLStreamProblem
from lazytamp.planner.values import ValueCodec, ValueHook

Fact = list[str]
S = TypeVar("S")  # a domain's parsed scene
Split = Literal["train", "test"]


def non_finite_number(data: Any, where: str = "") -> tuple[str, float] | None:
    """The path (``scene.tables[0].yaw``) and value of the first NaN or infinite number in JSON
    data (as Python's ``json`` reads ``NaN``, ``Infinity`` and ``1e999``), or None."""
    if isinstance(data, float):
        return None if math.isfinite(data) else (where, data)
    if isinstance(data, Mapping):
        for key, value in data.items():
            found = non_finite_number(value, f"{where}.{key}" if where else str(key))
            if found is not None:
                return found
    elif isinstance(data, (list, tuple)):
        for i, value in enumerate(data):
            found = non_finite_number(value, f"{where}[{i}]")
            if found is not None:
                return found
    return None


class ProblemDocument(BaseModel):
    model_config = ConfigDict(extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _finite_numbers(cls, data: Any) -> Any:
        """A NaN or infinite number anywhere in the document is refused, naming its field
        (a scene's own checks would otherwise misread it, e.g. as a block off its table)."""
        found = non_finite_number(data)
        if found is not None:
            raise ValueError(f"{found[0]}: must be a finite number, got {found[1]}")
        return data

    domain: str = Field(description="name of an installed domain, e.g. 'rearrangement'")
    name: str = "problem"
    family: str | None = None
    split: Split | None = None
    seed: int | None = Field(None, ge=-(2**63), le=2**63 - 1, description="a 64-bit integer")
    scene: dict[str, Any] = Field(
        description="the domain's scene; validated by the domain's own model"
    )
    init: list[Fact] = Field(
        default_factory=list, description="extra initial facts, e.g. ['on', 'b1', 'b2']"
    )
    goal: list[Fact] = Field(description="conjunction of goal facts, e.g. ['on', 'b1', 'red']")


@dataclass(frozen=True)
class CheckedDocument(Generic[S]):
    """A problem document its domain has checked, with the scene parsed by the domain's model.
    Only ``DomainPlugin.check`` makes one; every other hook takes it."""

    document: ProblemDocument
    scene: S

    @property
    def name(self) -> str:
        return self.document.name

    @property
    def goal(self) -> list[Fact]:
        return self.document.goal


@dataclass(frozen=True)
class Verdict:
    """The outcome of replaying a plan: valid, or the first violation (``action``: its index,
    None for the goal); ``actions`` the plan's length, ``checks`` configurations checked."""

    valid: bool
    violation: str | None = None
    action: int | None = None
    checks: int = 0
    actions: int = 0


class PlanError(ValueError):
    """A plan document that cannot be replayed as given; the message names the field."""


class UnsupportedHook(ValueError):
    """The domain does not offer this hook (e.g. "domain 'x' has no plan validator")."""

    def __init__(self, domain: str, hook: str) -> None:
        super().__init__(f"domain {domain!r} has no {hook}")
        self.domain = domain
        self.hook = hook


class UnknownDomainError(ValueError):
    pass


@dataclass(frozen=True)
class ProblemSummary:
    """A problem in a line: how many objects of each kind (``{"blocks": 4, "blockers": 2}``)
    and the goal in words."""

    objects: dict[str, int]
    goal_text: str


@dataclass(frozen=True)
class GoalParameter:
    """One argument of a goal predicate: its name and the object types it accepts."""

    name: str
    types: tuple[str, ...]


@dataclass(frozen=True)
class GoalPredicate:
    """A predicate a goal fact may use; ``text`` words a fact, ``{0}``, ``{1}`` its arguments."""

    name: str
    parameters: tuple[GoalParameter, ...]
    text: str = ""

    def words(self, args: list[str]) -> str:
        if self.text and len(args) == len(self.parameters):
            return self.text.format(*args)
        return f"{self.name}({', '.join(args)})"


@dataclass(frozen=True)
class ObjectSource:
    """Where objects of one type are in a scene's JSON: the ``key`` field of each item of the
    array ``array`` (``blocks[].name``)."""

    array: str
    key: str = "name"

    def names(self, scene: Mapping[str, Any]) -> list[str]:
        items = scene.get(self.array)
        if not isinstance(items, list):
            return []
        return [str(i[self.key]) for i in items if isinstance(i, dict) and self.key in i]


@dataclass(frozen=True)
class Placement:
    """What ``DomainPlugin.place`` puts where: an item of the scene's array ``array`` on an
    object of one of the types ``supports``; ``field`` names the choice in an editor (the
    server's messages about it say ``scene.<array>[i].<field>``)."""

    array: str
    supports: tuple[str, ...]
    field: str = "support"


@dataclass(frozen=True)
class ReferenceTable:
    """Published solve rates of a domain's families, for an evaluation to print beside its
    own: ``rows`` maps a method's row name (as ``planner.configs.NamedConfig.row`` names it)
    to family -> (percent solved, its standard deviation over seeds); ``source`` says where
    the numbers are from, ``time_limit`` and ``seeds`` how they were measured."""

    source: str
    rows: Mapping[str, Mapping[str, tuple[float, float]]]
    time_limit: float | None = None
    seeds: int | None = None
    problems_per_family: int | None = None


def _fact_words(predicates: Mapping[str, GoalPredicate], fact: Fact) -> str:
    if not fact:
        return "()"
    pred = predicates.get(fact[0])
    return pred.words(list(fact[1:])) if pred else f"{fact[0]}({', '.join(fact[1:])})"


class DomainPlugin(ABC, Generic[S]):
    """What a domain offers the planner, the CLI, the server, the 3-D view and the policy."""

    name: str
    families: tuple[str, ...] = ()  # problem families its generator knows (may be empty)
    scene_model: type[BaseModel] | None = None  # the pydantic model of ``scene`` (for editors)
    goal_predicates: tuple[GoalPredicate, ...] = ()
    object_types: Mapping[str, tuple[ObjectSource, ...]] = MappingProxyType({})
    placement: Placement | None = None
    reference: ReferenceTable | None = None  # published results on its families, if any

    @abstractmethod
    def check(self, doc: ProblemDocument) -> CheckedDocument[S]:
        """Validate ``doc.scene`` and the facts against the domain; raise
        ``pydantic.ValidationError`` or ``ValueError`` with a message naming the field."""

    @abstractmethod
    def build(self, checked: CheckedDocument[S], seed: int = 0) -> PDDLStreamProblem:
        """The planner's input for this document, with samplers seeded by ``seed``."""

    @abstractmethod
    def solution_to_json(self, checked: CheckedDocument[S], result: LazyResult) -> dict[str, Any]:
        """A JSON-safe plan: per action its name, arguments, bound values (and trajectories)."""

    def validate(self, checked: CheckedDocument[S], plan: Any) -> Verdict:
        """Replay ``plan`` (the JSON of ``solution_to_json``) on the problem: the first
        violation; ``PlanError`` naming the field for a malformed plan."""
        raise UnsupportedHook(self.name, "plan validator")

    def generate(self, family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
        """``count`` seeded problems of ``family``; raise ``ValueError`` for an unknown family."""
        raise UnsupportedHook(self.name, "problem generator")

    def iter_problems(
        self, family: str, split: str, count: int, seed: int
    ) -> Iterator[ProblemDocument]:
        """``generate``'s problems one at a time (a domain whose problems are slow to draw
        yields each when it is ready)."""
        return iter(self.generate(family, split, count, seed))

    def draw(self, checked: CheckedDocument[S]) -> Drawing:
        """The scene as plain data for a 3-D view (bodies and goal markers)."""
        raise UnsupportedHook(self.name, "drawing")

    def drawing_models(self) -> tuple[str, ...]:
        """The model files (URDF) that ``draw``'s bodies use, for a 3-D view to load ahead of
        its first drawing.  Default: none."""
        return ()

    def bodies_of_stream(
        self, checked: CheckedDocument[S], stream: str, inputs: Sequence[Any]
    ) -> tuple[str, ...]:
        """The bodies of ``draw(checked)`` that one evaluation of ``stream`` involves (a view
        highlights them when it fails: the block grasped and the blocker it collides with).
        ``inputs`` are the evaluation's values as the event stream carries them (JSON-safe).
        Default: every input that is a string (a view keeps those it draws)."""
        return tuple(v for v in inputs if isinstance(v, str))

    def ghosts_of_stream(
        self,
        checked: CheckedDocument[S],
        stream: str,
        inputs: Sequence[Any],
        outputs: Sequence[Any],
    ) -> tuple[Ghost, ...]:
        """Where one successful evaluation's sampled values live in ``draw(checked)``'s scene
        (``lazytamp.domains.view``: a ghost pose, conf or end-effector path); values as the
        event stream carries them.  Default: none."""
        return ()

    def moved_by_action(self, checked: CheckedDocument[S], action: str) -> Move | None:
        """What the abstract action ``action`` (as a skeleton lists it: "(place b1 #o3 red
        ...)") does to the scene's bodies; None when it moves nothing.  Default: None."""
        return None

    def plan_motion(self, checked: CheckedDocument[S], plan: Any) -> PlanMotion:
        """A solved plan (the JSON of ``solution_to_json``) as motion to play back: each
        action's joint trajectory segments, gripper and held body; ``PlanError`` naming the
        field for a malformed plan."""
        raise UnsupportedHook(self.name, "plan playback")

    def held_pose(
        self, checked: CheckedDocument[S], robot: str, joints: Sequence[float], grasp: Any
    ) -> tuple[Vec3, Quat]:
        """Where a body held with ``grasp`` (a ``MotionSegment``'s) is when ``robot``'s arm is
        at ``joints``: (position, quaternion x, y, z, w)."""
        raise UnsupportedHook(self.name, "plan playback")

    def encode(
        self, checked: CheckedDocument[S], state: Iterable[Atom] | None = None
    ) -> GraphEncoding:
        """The policy's graph of ``state`` (logical facts; None: the initial state) and the goal."""
        raise UnsupportedHook(self.name, "graph encoding")

    def encoder(self, checked: CheckedDocument[S]) -> StateEncoder | None:
        """``encode`` bound to ``checked`` (what ``PDDLStreamProblem.encoder`` carries to a
        learned policy); None when this domain has no graph encoding."""
        if type(self).encode is DomainPlugin.encode:
            return None

        def encode_state(state: frozenset[Atom]) -> GraphEncoding:
            return self.encode(checked, state)

        return encode_state

    def value_hooks(self) -> tuple[ValueHook, ...]:
        """How the domain's own value types (a pose, a grasp, a trajectory) are written as JSON,
        one ``ValueHook`` per type, for Φ's samples (``lazytamp.planner.values``; a value of a
        type without a hook is not kept).  Default: none (numbers, strings, tuples, lists and
        numpy arrays need none)."""
        return ()

    def value_codec(self) -> ValueCodec:
        """The codec of ``value_hooks`` (what ``PDDLStreamProblem.codec`` carries)."""
        return ValueCodec(self.value_hooks())

    def check_document(self, doc: ProblemDocument) -> ProblemDocument:
        """The checked envelope alone (what a store keeps)."""
        return self.check(doc).document

    def summarize(self, checked: CheckedDocument[S]) -> ProblemSummary:
        """How many objects the scene holds (per array named by ``object_types``) and the goal
        in words (each fact by its predicate's ``text``)."""
        scene = checked.document.scene
        arrays = sorted({src.array for srcs in self.object_types.values() for src in srcs})
        objects = {a: len(scene[a]) for a in arrays if isinstance(scene.get(a), list)}
        return ProblemSummary(objects, self.goal_words(checked.goal))

    def goal_words(self, goal: list[Fact]) -> str:
        """The goal conjunction in words, facts joined by commas."""
        predicates = {p.name: p for p in self.goal_predicates}
        return ", ".join(_fact_words(predicates, f) for f in goal)

    def new_scene(self) -> dict[str, Any]:
        """An empty scene to start editing from (the scene model's defaults; ``{}`` when the
        model needs fields)."""
        if self.scene_model is None:
            return {}
        try:
            return dict(self.scene_model().model_dump(mode="json"))
        except ValidationError:
            return {}

    def place(self, scene: dict[str, Any], obj: str, support: str) -> dict[str, Any]:
        """``scene`` with the object ``obj`` moved to rest on ``support`` (see ``placement``);
        ``ValueError`` naming the field when it cannot be."""
        raise UnsupportedHook(self.name, "placement")

    def place_at(
        self, scene: dict[str, Any], obj: str, x: float, y: float, yaw: float
    ) -> dict[str, Any]:
        """``scene`` with the object ``obj`` (of ``placement``'s array) standing at ``(x, y)``
        turned ``yaw`` about z, resting on the support under that point (its height from that
        support): what a 3-D view makes of dragging the object there.  ``ValueError`` naming
        the field and the reason (nothing under it, an overlap) when it cannot stand there."""
        raise UnsupportedHook(self.name, "placement at a point")

    def supports(self, scene: dict[str, Any]) -> dict[str, str | None]:
        """What each object of ``placement``'s array rests on in ``scene`` (None: nothing);
        ``{}`` when the domain does not say, ``ValueError`` for a scene it cannot read."""
        return {}

    def describe(self) -> dict[str, Any]:
        """What an editor needs to know of this domain, as JSON-safe data."""
        return {
            "name": self.name,
            "families": list(self.families),
            "splits": list(get_args(Split)),
            "scene_schema": self.scene_model.model_json_schema() if self.scene_model else {},
            "new_scene": self.new_scene(),
            "goal_predicates": [asdict(p) for p in self.goal_predicates],
            "object_types": {t: [asdict(s) for s in srcs] for t, srcs in self.object_types.items()},
            "placement": asdict(self.placement) if self.placement else None,
        }


_MODULES = {  # domain -> the module whose ``PLUGIN`` it is
    "pickplace2d": "lazytamp.domains.pickplace2d.plugin",
    "bottleneck": "lazytamp.domains.bottleneck.plugin",
    "rearrangement": "lazytamp.domains.rearrangement.plugin",
    "continuous_tamp": "lazytamp.domains.continuous_tamp.plugin",
    "discrete_tamp": "lazytamp.domains.discrete_tamp.plugin",
}
DOMAINS: Registry[DomainPlugin[Any]] = Registry("domain")
for _name, _module in _MODULES.items():
    DOMAINS.add_path(_name, f"{_module}:PLUGIN")
DEFAULT_DOMAIN = "rearrangement"  # the paper's domain (Section "Experimental Results")


def domain_names() -> list[str]:
    """The installed domains' names, sorted."""
    return sorted(DOMAINS.names())


def domain_modules() -> list[str]:
    """The plugin modules of the installed domains (for a worker to import ahead of a run)."""
    return list(_MODULES.values())


def get_domain(name: str) -> DomainPlugin[Any]:
    """The plugin registered under ``name``; ``UnknownDomainError`` naming the installed ones."""
    if name not in DOMAINS:
        raise UnknownDomainError(f"unknown domain {name!r}; installed: {', '.join(domain_names())}")
    return DOMAINS.get(name)


def load_document(data: dict[str, Any]) -> tuple[CheckedDocument[Any], DomainPlugin[Any]]:
    """Validate a problem document (envelope, then the domain's scene) and find its domain."""
    doc = ProblemDocument.model_validate(data)
    plugin = get_domain(doc.domain)
    return plugin.check(doc), plugin
