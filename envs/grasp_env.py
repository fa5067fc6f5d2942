"""The fm2gym environment: a hand and an object in PyBullet, with FM2 observation features.

:class:`FM2GraspEnv` composes a task (``envs/tasks.py``: Approach, Grasp, ApproachGrasp, each one class:
start, goals, success), the hand in physics (``envs/hand_robot.py``: actions, sensing) and the FM2 fields of the
episode's plan; ``envs/__init__.py`` registers the ids and their ``Dense`` variants. See the class
docstring for spaces, rewards, success and versions.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from fm2gym.envs.hand_robot import HandRobot
from fm2gym.envs.tasks import TASK_CLASSES, Task
from gymnasium import spaces
from gymnasium.utils import EzPickle

from fm2gym import fm2
from fm2gym.fields import episode_fields, row_norms
from fm2gym.hand import HandSpec
from fm2gym.planner import GraspPlanningError, Plan, PlannerConfig, Pregrasp, plan_grasp, plan_pregrasp
from fm2gym.scene import MAX_CLUTTER, OBJECT_KINDS, sample_scene

TASKS = tuple(TASK_CLASSES)
MAX_PATCH_SIZE = 15  # cells per side of the observation's velocity-map patch (patch_size**3 values)
MAX_RENDER_SIZE = 4096  # pixels per side of a rendered frame
REWARD_TYPES = ("sparse", "dense", "fm2")
#: The hands by name (the ``hand`` option): a thumb opposing two fingers, or four (the paper's future work).
HANDS = {"three_finger": HandSpec.three_finger, "five_finger": HandSpec.five_finger}
FEATURES = ("fm2", "none")
VERSIONS = (0, 1, 2)  # the class docstring's Versions
#: What the rewards read of a step's ``info`` besides the goals: the contacts (dense; sparse and fm2 from v1)
#: and, for fm2, the previous achieved goal. HER's buffer and the demonstrations keep them.
CONTACT_INFO_KEYS = ("tip_contacts", "other_contact", "collision")
REWARD_INFO_KEYS = CONTACT_INFO_KEYS + ("prev_achieved_goal",)


class FM2GraspEnv(gym.Env, EzPickle):
    """Precision grasping with a robotic hand in PyBullet, planned by Fast Marching Square.

    Hands (``hand``)
        ``"three_finger"`` (the default: a thumb opposing two fingers), ``"five_finger"`` (a thumb opposing
        four, the paper's future work; ``fm2gym/FiveFinger...`` ids) or a :class:`fm2gym.hand.HandSpec`.
        F below is the hand's number of fingers.

    Tasks (``task``)
        - ``"approach"`` (``fm2gym/Approach-v0``): from a random start, bring the palm to the pre-grasp pose
          (within ``palm_tolerance``) with every contact point reachable by its finger and the hand
          touching nothing.
        - ``"grasp"`` (``fm2gym/Grasp-v0``): the palm fixed at the pre-grasp pose, fingers at the FM2
          planner's pre-shape; close the fingertips onto the contact points into a precision grasp.
        - ``"approach_grasp"`` (``fm2gym/ApproachGrasp-v0``): approach, precision grasp, then lift the object
          5 cm and hold it for one simulated second.
        - or a :class:`fm2gym.envs.tasks.Task` instance: a new task is a subclass (its start, goal and success)
          passed as ``task=`` or registered with it in ``kwargs``.

    Action space
        ``Box(-1, 1, (3 + 3F,))`` for the tasks that move the palm, ``Box(-1, 1, (3F,))`` for ``grasp``
        (F fingers). The first three are the palm's velocity in the world, scaled by ``palm_speed``
        (m/s; the palm target moves ``palm_speed * dt`` per unit per step); then, per finger, the change of
        the (gamma, beta, alpha) joint targets, scaled by ``joint_step`` (rad per unit per step). Values
        outside [-1, 1] are clipped; joint targets are kept within the joint limits; a NaN or a wrong shape
        raises ``ValueError``.

    Observation space
        A ``Dict`` of ``observation``, ``achieved_goal`` and ``desired_goal`` (float32). The goals are the
        fingertip positions and the contact points' fingertip targets (3F each) -- for ``approach``, the
        palm position and the pre-grasp palm position (3 each). ``observation`` holds the palm position
        (3) and quaternion (4), the joint angles and velocities (3F each), the fingertip positions (3F), the
        object's position (3) and quaternion (4), a contact flag per fingertip (F), and with
        ``features="fm2"``: at the palm and at each fingertip, the velocity-map value, its gradient (3),
        the FM2 descent direction (3) and arrival time (s, at 1 m/s) toward the current goal; then a
        ``patch_size``-cubed patch of the velocity map around the palm (cells of ``patch_spacing`` m). In
        ``grasp`` the palm is held at its goal, so its arrival time and descent direction are 0. A fingertip's
        wave is the one the planner's grasp phase descends (:func:`fm2gym.fields.grasp_waves`): inside its
        finger's workspace with the palm at the pre-grasp pose, toward its contact; elsewhere its arrival
        time grows with the distance to the cells the wave reached, so the descent direction leads back
        into the workspace.
        ``features="none"`` leaves the FM2 features out. ``env.obs_layout`` maps each part's name
        (``palm_position``, ``palm_quaternion``, ``joint_angles``, ``joint_velocities``, ``fingertips``,
        ``object_position``, ``object_quaternion``, ``tip_contacts``, ``fm2_points``, ``fm2_patch``) to its
        slice of ``observation``.

    Rewards (``reward_type``), all from the batched :meth:`compute_reward`
        The reward's ``version`` (1, the ``-v1`` ids; 0, the ``-v0`` ids) decides two terms, marked below.

        - ``"sparse"``: 0 when every achieved goal is within ``distance_threshold`` of its desired goal and,
          in version 1, the hand touches as the task's success asks (every fingertip on the object and no
          other link on it; in ``approach``, nothing at all); else -1.
        - ``"dense"``: minus the summed goal distances (m), minus 0.5 when another link touches the object
          (no longer a precision grasp) and minus 0.5 when the hand touches the table or an obstacle; and
          a contact term: in version 1, minus 0.1 per fingertip not touching the object (in ``approach``,
          per fingertip touching it), so that no step's reward is above 0 and ending an episode by success
          is worth more than any other way on; in version 0, plus 0.1 per fingertip touching the object,
          whichever task.
        - ``"fm2"``: the sparse reward plus potential-based shaping ``gamma * Phi(s') - Phi(s)`` with the
          potential ``Phi = -sum of FM2 arrival times`` of the achieved goals to the desired ones (the
          Euclidean distance for goals other than the episode's own, as HER relabels them); at the agent's
          own discount (``gamma``, which ``fm2gym.baselines.train`` sets to the algorithm's) it leaves the
          optimal policy unchanged and, FM2 having no local minima, adds none (up to the episode's last
          step, whose shaping counts the potential of the state the episode ends in; near the goal, small).

    Success (``info["is_success"]``, on reset and every step; ``terminated`` on success)
        - approach: the palm within ``palm_tolerance`` of the pre-grasp pose, every contact target
          reachable by its finger (inverse kinematics), no hand contact with anything.
        - grasp: every fingertip touches the object and no other link does, each fingertip's contact lies
          within ``contact_tolerance`` of its target, and the measured contacts are in force closure
          (Ferrari-Canny epsilon > 0 from the measured normals). ``info`` also carries ``contact_error``
          (m, the largest fingertip-contact distance from its target) and ``epsilon`` (inf and 0 until
          every fingertip touches the object).
        - approach_grasp: the precision grasp, then the object held in the hand (touching it, whichever links)
          at least 5 cm above its start for one second (50 steps); dropping it (below 1 cm above its start
          after it rose) terminates the episode as a failure.
        Truncation comes from the time limit only (``max_episode_steps`` at registration).

    Planning
        Each reset samples a scene (``env.scene``) and makes the first stage of its FM2 plan, ``env.pregrasp``
        (a :class:`~fm2gym.planner.Pregrasp`: the contact points, the pre-grasp pose, the pre-shape and the
        approach's two FM2 waves, which ``grasp``, its palm starting at the pre-grasp pose, leaves to
        ``env.plan``): all that the observations and rewards need. A scene that has no feasible contact set,
        or (in the tasks that move the palm) whose object the palm cannot reach, is replaced by the next
        sample. The whole plan, ``env.plan`` (the palm path with the formation laws, the fingertip paths and
        their inverse kinematics), which :class:`~fm2gym.expert.FM2Expert` follows, is made on first use; it
        is None where a fingertip's FM2 path does not exist (``env.plan_error`` says why; rare, with heavy
        clutter).

    Versions (``version``: 1 unless a registered id passes 0 or 2)
        - v2 (the ids whose palm moves: ``fm2gym/Approach-v2``, ``fm2gym/ApproachDense-v2``,
          ``fm2gym/ApproachGrasp-v2``, ``fm2gym/ApproachGraspDense-v2`` and their ``FiveFinger`` twins; their
          latest): the palm's arrival time, in the features (and in ``approach`` the "fm2" reward's
          potential), leads to the pre-grasp pose (:func:`fm2gym.fields.approach_arrival`). In v1 it was the
          FM2 wave's time to the wave's goal 52.5-75 mm above the pose, where the straight descent starts,
          plus (in ``approach``) the descent's length: along the descent it rose toward the pose, flat over
          the last 2.5-32.5 mm (cells the wave never reaches), and its descent direction pointed back up or was 0
          (ApproachDense-v1, seeds 1000-1049: ``scripts/diagnose_approach.py feature``); the mean actions of
          PPO's agents came to rest 3-7 mm short of the pose or 4 mm past it (docs/results/learnability.md,
          sections 10 and 11). The rewards, tasks and success tests are v1's; the features' other entries
          and the ``grasp`` ids are unchanged (``version=2`` there builds v1's env).
        - v1 (every id, ``fm2gym/Grasp-v1``, ``fm2gym/GraspDense-v1``, ...): rewards that agree with success
          in ``approach`` and ``grasp`` (docs/results/learnability.md; the tasks, their success tests and
          the observations are v0's).
          The dense reward's contact term is a penalty: in v0 a step with every fingertip on the object
          earned about +0.3 (+0.296 on average over the FM2 expert's 30 Grasp episodes of seeds 1000-1029),
          so that touching the object without the precision grasp for the rest of the episode returned
          about +19, and the grasp itself, which ends the episode, at most the expert's -0.6. The sparse
          (and so the "fm2") reward's goal is reached only with the contacts success asks for: in v0, 370
          of the 400 expert steps with every fingertip within 1 cm of its goal were no grasp (the
          fingertips short of the object), and a policy holding them there earned what the grasp earns.
          Not yet in v1: ``approach_grasp``'s goal stays the contacts where the object started, so that
          its rewards do not pay for the lift its success asks for (the lift takes every fingertip about
          5 cm from its goal, while success only asks that the object be held up, by whichever links).
          A goal that follows the object is not enough: the FM2 expert's successful lifts turn the object
          in the hand, 8-18 mm from such targets, with two fingertips on it (seed 1001).
        - v0: initial release (not yet published; changed in place). Since the agents in the README were
          evaluated: the hand within the paper's limits (beta <= 90 deg, |gamma| <= 10 deg; the thumb's and
          fingers' bases moved), the approach by the paper's laws (so Grasp-v0 starts from their pre-shape),
          100 solver iterations per physics step; the fingertips' arrival times and descent directions
          those of the planner's own grasp-phase waves (before: a second wave on the 8 mm feature grid); the
          ``hand`` option and the ``fm2gym/FiveFinger...`` ids.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(
        self,
        task: str | Task = "grasp",
        object: str = "random",
        hand: str | HandSpec = "three_finger",
        clutter: int = 0,
        features: str = "fm2",
        reward_type: str = "sparse",
        patch_size: int = 3,
        patch_spacing: float = 0.02,
        palm_speed: float = 0.2,
        joint_step: float = 0.1,
        distance_threshold: float = 0.01,
        palm_tolerance: float = 0.01,
        contact_tolerance: float = 0.01,
        gamma: float = 0.99,
        render_mode: str | None = None,
        render_width: int = 480,
        render_height: int = 360,
        camera_distance: float = 0.45,
        camera_yaw: float = 45.0,
        camera_pitch: float = -30.0,
        camera_target: Sequence[float] | None = None,
        version: int = 1,
    ):
        # A pickled env carries its options and unpickles fresh, to be reset (PyBullet's client cannot be
        # pickled), as SB3's vectorised environments and multiprocessing do with environment factories.
        EzPickle.__init__(self, **{k: v for k, v in locals().items() if k not in ("self", "__class__")})
        if isinstance(task, Task):
            self._task = task
        elif isinstance(task, str) and task in TASK_CLASSES:
            self._task = TASK_CLASSES[task]()
        else:
            raise ValueError(f"task must be one of {TASKS} or a fm2gym.envs.tasks.Task, got {task!r}")
        if isinstance(hand, HandSpec):
            self.hand = hand
        elif isinstance(hand, str) and hand in HANDS:
            self.hand = HANDS[hand]()
        else:
            raise ValueError(f"hand must be one of {tuple(HANDS)} or a fm2gym.hand.HandSpec, got {hand!r}")
        if object != "random" and object not in OBJECT_KINDS:
            raise ValueError(f"object must be one of {OBJECT_KINDS + ('random',)}, got {object!r}")
        if features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {features!r}")
        if reward_type not in REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {REWARD_TYPES}, got {reward_type!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if not _whole(clutter) or not 0 <= clutter <= MAX_CLUTTER:
            raise ValueError(f"clutter must be a whole number of obstacles in [0, {MAX_CLUTTER}], got {clutter!r}")
        if not _whole(patch_size) or not 1 <= patch_size <= MAX_PATCH_SIZE:
            raise ValueError(f"patch_size must be a whole number of cells in [1, {MAX_PATCH_SIZE}], got {patch_size!r}")
        for name, v in (("render_width", render_width), ("render_height", render_height)):
            if not _whole(v) or not 1 <= v <= MAX_RENDER_SIZE:
                raise ValueError(f"{name} must be a whole number of pixels in [1, {MAX_RENDER_SIZE}], got {v!r}")
        if not (_real(camera_distance) and camera_distance > 0):
            raise ValueError(f"camera_distance must be a positive distance (m), got {camera_distance!r}")
        for name, v in (("camera_yaw", camera_yaw), ("camera_pitch", camera_pitch)):
            if not _real(v):
                raise ValueError(f"{name} must be a finite angle (deg), got {v!r}")
        if camera_target is not None and not (np.shape(camera_target) == (3,) and all(map(_real, camera_target))):
            raise ValueError(f"camera_target must be None or three finite coordinates (m), got {camera_target!r}")
        if not (_whole(version) and version in VERSIONS):
            raise ValueError(f"version must be one of {VERSIONS} (the class docstring's Versions), got {version!r}")
        if not (_real(gamma) and 0 <= gamma <= 1):
            raise ValueError(f"gamma must be a discount factor in [0, 1], got {gamma!r}")
        if (
            render_mode == "human"
            and sys.platform.startswith("linux")
            and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
        ):
            raise ValueError("render_mode='human' needs a display, and DISPLAY is not set: use 'rgb_array'")
        for name, v in (
            ("patch_spacing", patch_spacing),
            ("palm_speed", palm_speed),
            ("joint_step", joint_step),
            ("distance_threshold", distance_threshold),
            ("palm_tolerance", palm_tolerance),
            ("contact_tolerance", contact_tolerance),
        ):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")
        self.task, self.object_kind, self.clutter = self._task.name, object, int(clutter)
        self.features, self.reward_type = features, reward_type
        self.patch_size, self.patch_spacing = int(patch_size), float(patch_spacing)
        self.palm_speed, self.joint_step = float(palm_speed), float(joint_step)
        self.distance_threshold = float(distance_threshold)
        self.palm_tolerance, self.contact_tolerance = float(palm_tolerance), float(contact_tolerance)
        self.gamma, self.version = float(gamma), int(version)
        self.render_mode = render_mode
        self.camera = dict(
            width=int(render_width),
            height=int(render_height),
            distance=float(camera_distance),
            yaw=float(camera_yaw),
            pitch=float(camera_pitch),
            target=camera_target,
        )
        self.planner_config = PlannerConfig()
        self.robot = HandRobot(
            self.hand, self._task.moves_palm, self.palm_speed, self.joint_step, gui=render_mode == "human"
        )
        self.world, self.dt = self.robot.world, self.robot.dt
        n = self.hand.n_fingers
        self.moves_palm = self._task.moves_palm
        self.action_model, self.action_space = self.robot.action_model, self.robot.action_space
        goal_dim = 3 if self._task.palm_goal else 3 * n
        n_points = 1 + n
        sizes = {
            "palm_position": 3,
            "palm_quaternion": 4,
            "joint_angles": 3 * n,
            "joint_velocities": 3 * n,
            "fingertips": 3 * n,
            "object_position": 3,
            "object_quaternion": 4,
            "tip_contacts": n,
        }
        if features == "fm2":
            sizes |= {"fm2_points": n_points * 8, "fm2_patch": self.patch_size**3}
        ends = np.cumsum(list(sizes.values()))
        #: Where each part of ``observation`` lies in it: name -> slice (see the class docstring).
        self.obs_layout = {k: slice(int(e - m), int(e)) for (k, m), e in zip(sizes.items(), ends, strict=True)}
        obs_dim = int(ends[-1])
        inf = np.float32(np.inf)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-inf, inf, (obs_dim,), np.float32),
                "achieved_goal": spaces.Box(-inf, inf, (goal_dim,), np.float32),
                "desired_goal": spaces.Box(-inf, inf, (goal_dim,), np.float32),
            }
        )
        offsets = (np.arange(self.patch_size) - (self.patch_size - 1) / 2) * self.patch_spacing
        self._patch_offsets = np.stack(np.meshgrid(offsets, offsets, offsets, indexing="ij"), -1).reshape(-1, 3)
        self._palm_points = np.empty((1 + len(self._patch_offsets), 3))  # the palm and its patch, filled per step
        self.scene = None  # the episode's scene and the first stage of its plan, made at reset
        self.pregrasp: Pregrasp | None = None
        self._plan: Plan | None = None
        self.plan_error: Exception | None = None  # why the episode has no whole plan, if it has none
        self.plan_id = 0
        self.step_count = 0
        self._fields = None
        self.contacts: list = []  # this step's contacts of the hand, and the object's position (m): what the
        self.object_position = np.zeros(3)  # observation read, for the task's success test

    # --- episode set-up ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict[str, np.ndarray], dict]:
        if options:  # none is supported: a silently ignored option would be a wrong episode
            raise ValueError(f"reset options are not supported by this environment, got {sorted(options)!r}")
        super().reset(seed=seed)
        for _ in range(20):  # a sampled scene the planner cannot grasp is replaced by the next one
            scene = sample_scene(self.np_random, self.object_kind, clutter=self.clutter, hand=self.hand)
            try:
                pre = plan_pregrasp(scene, self.planner_config)
            except (fm2.NoPathError, GraspPlanningError):
                continue
            break
        else:
            raise RuntimeError("20 sampled scenes in a row had no feasible grasp plan")
        self.scene, self.pregrasp, self._plan, self.plan_error = scene, pre, None, None
        self.plan_id, self.step_count = self.plan_id + 1, 0
        start_palm, start_q = self._task.start(self)
        self.robot.reset(scene, pre.palm_rotation, start_palm, start_q)
        self.object_start = self.world.object_pose()[0]
        self._task.reset(self)
        self.goal = self._task.goal(self)
        self._fields = self._feature_fields(pre) if self.features == "fm2" or self.reward_type == "fm2" else None
        obs = self._observation()
        self._prev_achieved = obs["achieved_goal"].copy()  # not the last episode's: reset infos repeat too
        info = self._info(obs)
        return obs, info

    @property
    def plan(self) -> Plan | None:
        """The episode's whole kinematic plan (approach, precision grasp), made on first use from
        :attr:`pregrasp`, so that resets pay only for what the observations need. None before a reset, and
        where no whole plan exists (:attr:`plan_error` then holds the planner's error)."""
        if self._plan is None and self.pregrasp is not None and self.plan_error is None:
            try:
                self._plan = plan_grasp(self.scene, self.planner_config, pregrasp=self.pregrasp)
            except (fm2.NoPathError, GraspPlanningError) as err:
                self.plan_error = err
        return self._plan

    def expert_view(self) -> dict:
        """What a scripted policy needs of the episode, in one call (one message under a VecEnv): ``plan_id``
        (changes with every reset; fetch :attr:`plan` when it does), ``task`` (its name), the task's
        ``plan_part`` and ``lifts`` (:class:`fm2gym.envs.tasks.Task`), ``step_count``,
        ``action_model``, ``obs_layout``, the current ``palm_target`` and ``joint_targets``, and
        ``plan_error``."""
        return {
            "plan_id": self.plan_id,
            "task": self.task,
            "plan_part": self._task.plan_part,
            "lifts": self._task.lifts,
            "step_count": self.step_count,
            "action_model": self.action_model,
            "obs_layout": self.obs_layout,
            "palm_target": self.palm_target.copy(),
            "joint_targets": self.joint_targets.copy(),
            "plan_error": self.plan_error,
        }

    def _feature_fields(self, pre: Pregrasp):
        """The episode's FM2 fields (:func:`fm2gym.fields.episode_fields`), with the task's palm arrival time."""
        return episode_fields(pre, self._task.palm_arrival(self), self._task.tip_goals)

    # --- stepping ------------------------------------------------------------------------------------------
    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {np.asarray(action).tolist()}")
        if self.pregrasp is None:
            raise RuntimeError("call reset() before step()")
        self.robot.set_action(a)
        self.step_count += 1
        obs = self._observation()
        info = self._info(obs)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        self._prev_achieved = obs["achieved_goal"].copy()
        terminated = bool(info["is_success"] or info.get("dropped", False))
        return obs, reward, terminated, False, info

    # --- observations --------------------------------------------------------------------------------------
    def _observation(self):
        sensed = self.robot.get_obs()
        palm, quat, tips = sensed["palm_position"], sensed["palm_quaternion"], sensed["fingertips"]
        q, dq = sensed["joint_angles"], sensed["joint_velocities"]
        obj_pos, obj_quat = sensed["object_position"], sensed["object_quaternion"]
        self.object_position = obj_pos  # read once a step: the success tests use it too
        self.contacts = sensed["contacts"]
        touching = {c.link for c in self.contacts if c.other == "object"}
        flags = np.array([f"{f.name}_tip" in touching for f in self.hand.fingers], dtype=float)
        parts = [palm, quat, q.ravel(), dq.ravel(), tips.ravel(), obj_pos, obj_quat, flags]
        if self.features == "fm2":
            parts.append(self._features(palm, tips))
        observation = np.concatenate(parts).astype(np.float32)
        achieved = palm if self._task.palm_goal else tips.ravel()
        return {
            "observation": observation,
            "achieved_goal": np.asarray(achieved, dtype=np.float32),
            "desired_goal": self.goal.astype(np.float32),
        }

    def _features(self, palm, tips):
        f = self._fields
        n = len(tips)
        pts = self._palm_points
        np.add(palm, self._patch_offsets, out=pts[1:])
        pts[0] = palm
        # One gather: the palm with its patch on the scene grid (W, grad W, T, grad T), the fingertips on
        # theirs (W, grad W), and each fingertip's T and grad T on its finger's grasp-phase wave (none while
        # approaching).
        palm_s, tip_s, own = f.sample(pts, tips)
        rows = np.empty((1 + n, 8))  # W, grad W, T, grad T
        rows[0] = palm_s[0]
        rows[1:, :4] = tip_s
        rows[1:, 4:] = own if own is not None else 0.0
        grad_t = rows[:, 5:8]
        norm = row_norms(grad_t)[:, None]
        out = np.empty((1 + n, 8))  # W, grad W, descent direction, T
        out[:, :4] = rows[:, :4]
        out[:, 4:7] = 0.0
        np.divide(-grad_t, norm, out=out[:, 4:7], where=norm > 0)
        out[:, 7] = rows[:, 4]
        return np.concatenate([out.ravel(), palm_s[1:, 0]])

    # --- success and reward --------------------------------------------------------------------------------
    def _info(self, obs):
        contacts = self.contacts
        tip_names = [f"{f.name}_tip" for f in self.hand.fingers]
        on_object = [c for c in contacts if c.other == "object"]
        info = {
            "other_contact": any(c.link not in tip_names for c in on_object),
            "collision": any(c.other != "object" for c in contacts),
            "tip_contacts": int(sum(any(c.link == name for c in on_object) for name in tip_names)),
            "prev_achieved_goal": getattr(self, "_prev_achieved", obs["achieved_goal"]).copy(),
        }
        info["is_success"] = bool(self._task.success(self, obs, info))
        return info

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: dict | Sequence[dict]
    ) -> float | np.ndarray:
        """Rewards for a batch (or one) of achieved and desired goals; ``info`` a dict or a sequence of them."""
        ag = np.asarray(achieved_goal, dtype=float)
        dg = np.asarray(desired_goal, dtype=float)
        single = ag.ndim == 1
        ag, dg = np.atleast_2d(ag), np.atleast_2d(dg)
        infos = [info] * len(ag) if isinstance(info, dict) else list(info)
        contacts = CONTACT_INFO_KEYS if self.version else ()
        needed = {"dense": CONTACT_INFO_KEYS, "sparse": contacts, "fm2": ("prev_achieved_goal",) + contacts}
        missing = [k for k in needed[self.reward_type] if any(k not in i for i in infos)]
        if missing:  # e.g. SB3's HerReplayBuffer without copy_info_dict=True passes empty infos
            raise ValueError(
                f"reward_type={self.reward_type!r} needs {missing} in every info passed to compute_reward (with "
                "SB3's HerReplayBuffer, set replay_buffer_kwargs copy_info_dict=True)"
            )
        d = np.linalg.norm((ag - dg).reshape(len(ag), -1, 3), axis=-1)  # (B, goals)
        reached = np.all(d <= self.distance_threshold, axis=1)
        if self.reward_type == "dense" or self.version:
            touch = np.array([i["tip_contacts"] for i in infos], dtype=float)
            other = np.array([i["other_contact"] for i in infos], dtype=bool)
            hit = np.array([i["collision"] for i in infos], dtype=bool)
        if self.version:  # reached only touching as success asks
            if self._task.tip_goals:
                reached &= (touch == self.hand.n_fingers) & ~other
            else:
                reached &= (touch == 0) & ~other & ~hit
        sparse = reached.astype(float) - 1.0
        if self.reward_type == "sparse":
            reward = sparse
        elif self.reward_type == "dense":
            if self.version == 0:
                contact = 0.1 * touch
            elif self._task.tip_goals:
                contact = -0.1 * (self.hand.n_fingers - touch)
            else:  # approaching, a fingertip on the object is a contact the task forbids
                contact = -0.1 * touch
            reward = -d.sum(axis=1) + contact - 0.5 * other - 0.5 * hit
        else:
            prev = np.array([i["prev_achieved_goal"] for i in infos], dtype=float)
            reward = sparse + self.gamma * self._potential(ag, dg) - self._potential(prev, dg)
        return reward[0] if single else reward

    def _potential(self, ag, dg):
        """Minus the summed FM2 arrival times of the achieved goals to the desired ones (see the docstring)."""
        out = np.empty(len(ag))
        own = np.all(np.isclose(dg, self.goal[None], atol=1e-6), axis=1)
        f = self._fields
        for b in range(len(ag)):
            pts = ag[b].reshape(-1, 3)
            if own[b] and f is not None:
                if self._task.palm_goal:
                    out[b] = -f.palm(pts)[0, 4]
                else:
                    out[b] = -f.tip_arrivals(pts)[:, 0].sum()
            else:
                out[b] = -np.linalg.norm(pts - dg[b].reshape(-1, 3), axis=1).sum()
        return out

    # --- rendering and closing -----------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        c = self.camera
        # By default the camera looks at a point 5 cm above where the object started: the lift stays in view.
        target = c["target"] if c["target"] is not None else self.object_start + np.array([0.0, 0.0, 0.05])
        return self.world.render(c["width"], c["height"], target, c["distance"], c["yaw"], c["pitch"])

    @property
    def palm_target(self) -> np.ndarray:
        """The palm's commanded position (m)."""
        return self.robot.palm_target

    @property
    def joint_targets(self) -> np.ndarray:
        """The joints' commanded angles (F, 3; rad)."""
        return self.robot.joint_targets

    def close(self) -> None:
        self.robot.close()


def _whole(v) -> bool:
    """Whether ``v`` is an integer (a bool is not)."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _real(v) -> bool:
    """Whether ``v`` is a finite real number (a bool is not)."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and bool(np.isfinite(v))


__all__ = ["FM2GraspEnv", "TASKS", "REWARD_TYPES", "FEATURES", "HANDS"]
