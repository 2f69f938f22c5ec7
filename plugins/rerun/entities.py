"""Every Rerun entity path and timeline pgrc writes, in one place (documented in docs/rerun.md).

Timelines
    ``evaluation``  sequence: the global index of an evaluation (``evaluations.jsonl`` ``index``).
    ``sim_time``    duration: simulated seconds since the start of an experiment.

World (``world/``)
    ``world/field/<body>/<shape>``                 static: the field plane, lines, goals (bodies
                                                     welded to the world), logged once.
    ``world/rollouts/<eval>/<repeat>/robot/<body>``  Transform3D of a robot body over ``sim_time``;
                                                     its geoms are the children ``.../<shape>``.
    ``world/rollouts/<eval>/<repeat>/ball``          Transform3D of the ball, with its sphere.
    ``world/rollouts/<eval>/<repeat>/ball_trail``    LineStrips3D: the whole path of the ball.
    ``world/rollouts/<eval>/<repeat>/phases``        TextLog: each behavior phase, at its start.

    ``<eval>`` is the evaluation index; the final re-evaluations (records without an index) get
    the indices after the last evaluation, one per strategy, and ``<repeat>`` counts their
    experiments.

    ``<shape>`` is one of ``boxes``, ``spheres`` (Ellipsoids3D), ``capsules``, ``cylinders``,
    ``mesh<geom id>``; all the geoms of one kind in a body are one batch.

Learning (``learning/``), all on the ``evaluation`` timeline
    ``learning/fitness/<strategy>/layer<l>/<role>``  fitness of every evaluation (points).
    ``learning/center/<strategy>/layer<l>``          fitness of the centers (the learning curve).
    ``learning/best/<strategy>/layer<l>``            best center fitness so far.
    ``learning/relevance/<session>/<param>``         relevance R_j of every parameter (Fig. 6).
    ``learning/relevance/<session>/threshold``       T_r, the relevance threshold.
    ``learning/active/<session>``                    size of the active set J.
    ``learning/cluster/<session>``                   number of other sessions in its contiguity
                                                     cluster P_v (0: none contiguous).
    ``learning/log``                                 TextLog: clusters, failures, messages.
"""

from __future__ import annotations

EVALUATION = "evaluation"
SIM_TIME = "sim_time"

WORLD = "world"
FIELD = "world/field"
ROLLOUTS = "world/rollouts"

LEARNING = "learning"
FITNESS = "learning/fitness"
CENTER = "learning/center"
BEST = "learning/best"
RELEVANCE = "learning/relevance"
ACTIVE = "learning/active"
CLUSTER = "learning/cluster"
LOG = "learning/log"


def part(name: object) -> str:
    """One entity path part, escaped (names may hold spaces or slashes)."""
    import rerun as rr

    return rr.escape_entity_path_part(str(name))


def field_body(body: str) -> str:
    return f"{FIELD}/{part(body)}"


def rollout(evaluation: int, repeat: int) -> str:
    return f"{ROLLOUTS}/{evaluation}/{repeat}"


def rollout_evaluation(evaluation: int) -> str:
    return f"{ROLLOUTS}/{evaluation}"


def rollout_body(evaluation: int, repeat: int, body: str, kind: str) -> str:
    """``kind`` is ``robot`` or ``ball`` (the ball is the body itself, not a child)."""
    base = rollout(evaluation, repeat)
    return f"{base}/ball" if kind == "ball" else f"{base}/robot/{part(body)}"


def ball_trail(evaluation: int, repeat: int) -> str:
    return f"{rollout(evaluation, repeat)}/ball_trail"


def fitness(strategy: str, layer: int, role: str) -> str:
    return f"{FITNESS}/{part(strategy)}/layer{layer}/{part(role)}"


def center(strategy: str, layer: int) -> str:
    return f"{CENTER}/{part(strategy)}/layer{layer}"


def best(strategy: str, layer: int) -> str:
    return f"{BEST}/{part(strategy)}/layer{layer}"


def relevance(session: str, param: str) -> str:
    return f"{RELEVANCE}/{part(session)}/{part(param)}"


def relevance_threshold(session: str) -> str:
    return f"{RELEVANCE}/{part(session)}/threshold"


def active(session: str) -> str:
    return f"{ACTIVE}/{part(session)}"


def cluster(session: str) -> str:
    return f"{CLUSTER}/{part(session)}"
