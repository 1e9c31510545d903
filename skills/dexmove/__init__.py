"""The DexMove skill, ``move_object_to_pose`` (paper Sec. 4): contact from the object point cloud, a 30 Hz
push with TaFo-Net and DexMove-Policy, verification.

==================  =================================================================================
module              what
==================  =================================================================================
:mod:`.skill`       the skill: phases perceive -> contact -> push -> verify, recoveries, corrections
:mod:`.config`      :class:`MoveConfig`, every setting with its unit
:mod:`.contact`     establishing contact: perceive, choose (:mod:`.candidates`), transit, descend
:mod:`.push`        the 30 Hz step: observe -> check (:mod:`.checks`) -> plan -> command
:mod:`.targets`     the target shown to the networks (yaw look-ahead, residual floor)
:mod:`.swing`       the swing detour for far turns over short distances
:mod:`.hand_safety` the self-collision filter and reflex on every hand command
:mod:`.methods`     ``--method``: the planners of DexMove and its ablations
:mod:`.networks`    the shipped networks as planners (:mod:`.planners` holds the planner protocols)
:mod:`.replan`, :mod:`.dagger`, :mod:`.open_loop`   the model-based expert, DAgger, the open-loop baseline
==================  =================================================================================
"""

from .config import MoveConfig
from .methods import METHOD_NAMES, Method, planners_for
from .planners import ContactCandidate, ContactPlanner, ForcePlanner, HandPlan, MotionPolicy
from .recorder import PushRecorder
from .skill import MoveObjectToPose
from .state import ContactOutcome, PushOutcome
from .targets import shown_target

__all__ = [
    "METHOD_NAMES", "ContactCandidate", "ContactOutcome", "ContactPlanner", "ForcePlanner", "HandPlan", "Method",
    "MotionPolicy", "MoveConfig", "MoveObjectToPose", "PushOutcome", "PushRecorder", "planners_for", "shown_target",
]
