"""The paper's two-phase FM2 grasp planner, kinematic (scene -> plan), one module per stage; its public
import path is :mod:`fm2gym.planner`. World frame, metres, radians; plan steps of ``PlannerConfig.dt`` s.

1. Contacts and pre-grasp (:mod:`~fm2gym.planning.grasp_choice`): a contact triangle with its barycentre at
   the object's centre (:mod:`fm2gym.contacts`), and a palm stand-off from the fingers' workspace analysis
   (:func:`fm2gym.workspace.standoff_range`) at which every contact is reachable and the hand, closed on
   the contacts, touches nothing else.
2. Approach (section III-B): an FM2 path for the leader (the palm centre) on the scene grid, in the
   configuration space of the open hand (obstacles grown by the hand's half width and swept back along the
   approach by the fingers' length), to a point above the pre-grasp pose, then straight down the approach
   axis onto it (:mod:`~fm2gym.planning.palm_path`). The formation laws of :mod:`fm2gym.formation` drive the
   fingers from the grey level of the laws' map at the leader (the scene's solids and the environment's
   walls; :mod:`~fm2gym.planning.laws`): eqs. (4)-(5) open the hand while the grey level does not fall, the
   first negative gradient switches to eqs. (6)-(7), which close each finger until its fingertip's grey
   level passes its maximum, and the approach stops where the grey level at the leader reaches its value at
   the pre-grasp pose (the stand-off of the workspace analysis).
3. Grasp (section III-C; :mod:`~fm2gym.planning.grasp_phase`): the palm fixed, each fingertip a leader: the
   cells outside its finger's workspace become walls, both FM2 waves are recomputed around it, and its path
   runs to its contact point; the paths are timed to arrive together and followed by the fingers' inverse
   kinematics until the grey level of each contact's map at its fingertip says the contact is reached.

The palm's orientation is fixed throughout (the paper moves the leader only): the palm faces the approach
direction, its x axis along the object's.

The modules, bottom up (each imports only those above it): :mod:`~fm2gym.planning.types` (settings,
refusals, the stages' results), :mod:`~fm2gym.planning.sampling` and :mod:`~fm2gym.planning.hand_clearance`
(helpers), the three stages' modules, :mod:`~fm2gym.planning.plan_metrics` and
:mod:`~fm2gym.planning.pipeline` (:func:`~fm2gym.planning.pipeline.plan_pregrasp` for stages 1 and 2,
:func:`~fm2gym.planning.pipeline.plan_grasp` for the whole plan). The package imports neither
:mod:`fm2gym.fields` (which builds on it) nor Gymnasium or PyBullet.
"""
