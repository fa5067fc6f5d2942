"""The fm2gym environment: a hand and an object in PyBullet, with FM2 observation features.

:class:`FM2GraspEnv` composes its declared parts: the options (``envs/options.py``, one self-checking
dataclass), a task (``envs/tasks.py``: start, goals, success, its own episode state), a reward
(``envs/rewards.py``), the hand in physics (``envs/hand_robot.py``: actions, sensing) and the observation
terms (``envs/observations.py``) over the FM2 fields of the episode's plan; ``envs/__init__.py`` registers the
ids. See the class docstring for spaces, rewards, success and versions.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import replace

import gymnasium as gym
import numpy as np
from fm2gym.envs.hand_robot import HandRobot
from fm2gym.envs.observations import BASE_TERMS, FM2_TERMS, FM2Sampler, ObsTerm, ObsView
from fm2gym.envs.observations import layout as term_layout
from fm2gym.envs.options import FEATURES, MAX_PATCH_SIZE, MAX_RENDER_SIZE, RENDER_MODES, EnvOptions
from fm2gym.envs.rewards import CONTACT_INFO_KEYS, REWARD_INFO_KEYS, REWARDS, RewardContext
from fm2gym.envs.scene_pool import ScenePool
from fm2gym.envs.tasks import LIFT_HEIGHT, TASKS, Task, TaskContext
from gymnasium import spaces
from gymnasium.utils import EzPickle

from fm2gym import fm2
from fm2gym.fields import episode_fields
from fm2gym.hand import HANDS, HandSpec
from fm2gym.layouts import opening_bearing
from fm2gym.planner import GraspPlanningError, Plan, PlannerConfig, Pregrasp, plan_grasp, plan_pregrasp
from fm2gym.scene import sample_scene
from fm2gym.workspace import check_hand

__all__ = [
    "FM2GraspEnv",
    "TASKS",
    "REWARD_TYPES",
    "FEATURES",
    "HANDS",
    "REWARD_INFO_KEYS",
    "CONTACT_INFO_KEYS",
    "MAX_PATCH_SIZE",
    "MAX_RENDER_SIZE",
]

REWARD_TYPES = tuple(REWARDS)
#: How many sampled scenes in a row may have no feasible grasp plan before a reset gives up.
SCENE_TRIES = 20
#: The camera's default yaw (deg); in a shelf (``fm2gym.layouts.opening_bearing``) it looks straight into the
#: opening, and other yaws turn from there.
CAMERA_YAW = 45.0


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
        ``features="none"`` leaves the FM2 features out. The terms are declared once (:attr:`obs_terms`,
        ``envs/observations.py``); ``env.obs_layout`` maps each term's name
        (``palm_position``, ``palm_quaternion``, ``joint_angles``, ``joint_velocities``, ``fingertips``,
        ``object_position``, ``object_quaternion``, ``tip_contacts``, ``fm2_points``, ``fm2_patch``) to its
        slice of ``observation``.

    Rewards (``reward_type``; ``envs/rewards.py``, or a :class:`fm2gym.envs.rewards.Reward` instance), all
    from the batched :meth:`compute_reward`
        The reward's ``version`` (1, the ``-v1`` and ``-v2`` ids; 0, the ``-v0`` ids) decides two terms, marked
        below; ApproachGrasp's version 3 has rewards of its own (Versions). ``distance_threshold`` is the
        task's own unless given (0.01 m; 4 mm in Grasp v2).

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
          within ``contact_tolerance`` of its target (the task's own unless given: 0.01 m; 4 mm in v2), and the
          measured contacts are in force closure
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
        ``layout`` (:data:`fm2gym.layouts.LAYOUTS`) sets the solids around the object: ``"table"`` (the
        default) none but ``clutter``'s, kept 14 cm away; ``"clutter_near"`` three boxes 3-8 cm from it, one
        on the palm start's side; ``"bin"`` four walls around it, open above; ``"shelf"`` a compartment with
        a top, open toward the palm's start in front of it, where the planner tilts the approach toward the
        opening if the vertical one has no room (``fm2gym/layouts.py``). The shelf's episodes run longer than
        the ids' step limits allow: pass ``max_episode_steps`` 1.6x the id's
        (:data:`fm2gym.layouts.EPISODE_SCALE`). Rendered, the camera's yaw turns with the shelf's opening.

    The planner (``planner``)
        None (the default): ``PlannerConfig()``, the planner every version's results were made with.
        ``"paper_route"``: the palm's route as the paper draws it, its turns bounded, its stop read on the grey
        level and the laws' map made from the scene's own solids (:meth:`fm2gym.planner.PlannerConfig.paper_route`;
        docs/planner-notes.md); or any :class:`~fm2gym.planner.PlannerConfig`, or a dict of its settings (a sweep
        file's ``env_kwargs``). The plan, the expert and the FM2 features follow it.

    Training scenes (``scene_pool``)
        0 (the default): every reset samples a new scene. ``scene_pool=N`` (1 to 1000): each reset draws one
        of N fixed scenes (``env.scene_pool``, ``envs/scene_pool.py``), whose plan's first stage and FM2 maps
        are made on its first draw and kept, so that later resets skip the planner; as Procgen's
        ``num_levels``, for training runs whose short episodes would otherwise spend their time resetting.
        The pool's scenes come from a bit generator of their own, so none is an integer seed's; evaluation
        (``fm2gym.baselines.evaluate``) runs without a pool. About 4.7 MB of memory per scene.

    Versions (``version``: 1 unless a registered id passes another; each its own task and reward classes (an
    instance passed as ``task`` or ``reward_type`` is its own version, and is copied per env), the
    findings behind each change in docs/versions.md; a version a task does not have is a ``ValueError``)
        - v3 (the ApproachGrasp ids): rewards that pay for the lift: sparse 0 exactly on the steps that succeed,
          dense staged (v1's less 1 until a precision grasp, then -1 plus the held object's height as a
          fraction of 5 cm, less 0.5 for a collision); ``info`` reports ``grasped_once``.
        - v2 (Grasp): the fingers start from the pre-shape jittered (up to 0.1 rad a joint), the contacts within
          4 mm (``contact_tolerance`` and ``distance_threshold`` default to 4 mm).
        - v2 (the ids whose palm moves): the palm's arrival time (features; approach's "fm2" potential) leads
          to the pre-grasp pose, not to the approach wave's goal above it.
        - v1 (every id): the dense contact term a penalty; the sparse and "fm2" goals reached only with the
          contacts success asks for.
        - v0: initial release.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 50}
    #: The terms of ``observation``, in order (``envs/observations.py``); those marked ``fm2`` only with
    #: ``features="fm2"``. A subclass adds one by extending this tuple.
    obs_terms: tuple[ObsTerm, ...] = BASE_TERMS + FM2_TERMS

    def __init__(
        self,
        task: str | Task = "grasp",
        object: str = "random",
        hand: str | HandSpec = "three_finger",
        clutter: int = 0,
        layout: str = "table",
        features: str = "fm2",
        reward_type: str = "sparse",
        patch_size: int = 3,
        patch_spacing: float = 0.02,
        palm_speed: float = 0.2,
        joint_step: float = 0.1,
        distance_threshold: float | None = None,
        palm_tolerance: float = 0.01,
        contact_tolerance: float | None = None,
        gamma: float = 0.99,
        render_mode: str | None = None,
        render_width: int = 480,
        render_height: int = 360,
        camera_distance: float = 0.45,
        camera_yaw: float = CAMERA_YAW,
        camera_pitch: float = -30.0,
        camera_target: Sequence[float] | None = None,
        version: int = 1,
        scene_pool: int = 0,
        planner: PlannerConfig | dict | str | None = None,
    ):
        # A pickled env carries its options and unpickles fresh, to be reset (PyBullet's client cannot be
        # pickled), as SB3's vectorised environments and multiprocessing do with environment factories.
        kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        EzPickle.__init__(self, **kwargs)
        self.options = opts = EnvOptions(**kwargs)
        # A task or reward instance given as an option is copied: envs made from one registration share none.
        self._task = copy.deepcopy(opts.task_for(opts.version))
        self._reward = copy.deepcopy(opts.reward_for(opts.version))
        self.hand = opts.hand_spec
        #: What each step's ``info`` carries for the rewards (HER's buffer and the demonstrations keep them).
        self.reward_info_keys = tuple(dict.fromkeys(REWARD_INFO_KEYS + tuple(self._reward.info_keys)))
        self._set_option_attributes(opts)
        self.planner_config = opts.planner_config
        check_hand(self.hand, self.planner_config.grasp_spacing)  # a hand too large to plan for: refused now
        self.robot = HandRobot(
            self.hand, self._task.moves_palm, self.palm_speed, self.joint_step, gui=render_mode == "human"
        )
        self.world, self.dt = self.robot.world, self.robot.dt
        self.moves_palm = self._task.moves_palm
        self.action_model, self.action_space = self.robot.action_model, self.robot.action_space
        self._terms = tuple(t for t in self.obs_terms if self.features == "fm2" or not t.fm2)
        #: Where each term of ``observation`` lies in it: name -> slice (see the class docstring).
        self.obs_layout = term_layout(self._terms, self.hand, self.patch_size)
        self.observation_space = self._observation_space()
        self._sampler = FM2Sampler(self.patch_size, self.patch_spacing)
        #: The training scenes' pool (``scene_pool=N``, ``envs/scene_pool.py``), or None: a new scene every episode.
        self.scene_pool = None
        if opts.scene_pool:
            fields = self._feature_fields if self.features == "fm2" or self.reward_type == "fm2" else None
            self.scene_pool = ScenePool(opts.scene_pool, self._sample_plannable_scene, fields)
        self.scene = None  # the episode's scene and the first stage of its plan, made at reset
        self.pregrasp: Pregrasp | None = None
        self._plan: Plan | None = None
        self.plan_error: Exception | None = None  # why the episode has no whole plan, if it has none
        self.plan_id = 0
        self.step_count = 0
        self._ready, self._closed = False, False  # reset and not closed since: what step() needs
        self._fields = None
        self._context: TaskContext | None = None  # the episode's, for the task; set at reset
        self._reward_context = self._reward_context_for(None)
        self.contacts: list = []  # this step's contacts of the hand, and the object's position (m): what the
        self.object_position = np.zeros(3)  # observation read, for the task's success test

    def _set_option_attributes(self, opts: EnvOptions) -> None:
        """The options as the env's attributes, by their names (``task`` and ``reward_type`` as names)."""
        self.task, self.reward_type = self._task.name, self._reward.name
        self.object_kind, self.clutter, self.features = opts.object, opts.clutter, opts.features
        self.layout = opts.layout
        self.patch_size, self.patch_spacing = opts.patch_size, opts.patch_spacing
        self.palm_speed, self.joint_step = opts.palm_speed, opts.joint_step
        t = self._task  # the thresholds not given: the task's own
        self.distance_threshold = t.distance_threshold if opts.distance_threshold is None else opts.distance_threshold
        self.contact_tolerance = t.contact_tolerance if opts.contact_tolerance is None else opts.contact_tolerance
        self.palm_tolerance = opts.palm_tolerance
        self.gamma, self.version = opts.gamma, opts.version
        self.render_mode = opts.render_mode
        self.camera = dict(
            width=opts.render_width,
            height=opts.render_height,
            distance=float(opts.camera_distance),
            yaw=float(opts.camera_yaw),
            pitch=float(opts.camera_pitch),
            target=opts.camera_target,
        )

    def _observation_space(self) -> spaces.Dict:
        goal_dim = 3 if self._task.palm_goal else 3 * self.hand.n_fingers
        obs_dim = max(s.stop for s in self.obs_layout.values())
        inf = np.float32(np.inf)
        return spaces.Dict(
            {
                "observation": spaces.Box(-inf, inf, (obs_dim,), np.float32),
                "achieved_goal": spaces.Box(-inf, inf, (goal_dim,), np.float32),
                "desired_goal": spaces.Box(-inf, inf, (goal_dim,), np.float32),
            }
        )

    # --- episode set-up ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict[str, np.ndarray], dict]:
        if options:  # none is supported: a silently ignored option would be a wrong episode
            raise ValueError(f"reset options are not supported by this environment, got {sorted(options)!r}")
        self._check_open("reset")
        self._ready = False  # until this reset has finished: a reset that raises leaves the env to be reset
        super().reset(seed=seed)
        entry = self.scene_pool.draw(self.np_random) if self.scene_pool is not None else None
        scene, pre = (
            (entry.scene, entry.pregrasp) if entry is not None else self._sample_plannable_scene(self.np_random)
        )
        self.scene, self.pregrasp, self._plan, self.plan_error = scene, pre, None, None
        self.plan_id, self.step_count = self.plan_id + 1, 0
        ctx = self._episode_context(pre)
        start_palm, start_q = self._task.start(ctx)
        self.robot.reset(scene, pre.palm_rotation, start_palm, start_q)
        self.object_start = self.world.object_pose()[0]
        self._context = ctx = replace(ctx, object_start=self.object_start)
        self._task.reset(ctx)
        self.goal = self._task.goal(ctx)
        if entry is not None:
            self._fields = entry.fields
        else:
            self._fields = self._feature_fields(pre) if self.features == "fm2" or self.reward_type == "fm2" else None
        self._reward_context = self._reward_context_for(self.goal)
        obs = self._observation()
        self._prev_achieved = obs["achieved_goal"].copy()  # not the last episode's: reset infos repeat too
        info = self._info(obs)
        self._ready = True
        return obs, info

    def _check_open(self, call: str) -> None:
        """A RuntimeError naming ``call`` once the env is closed."""
        if self._closed:
            raise RuntimeError(f"{call}() after close(): this env's physics is gone; make a new env")

    def _sample_plannable_scene(self, rng: np.random.Generator):
        """The next scene sampled with ``rng``, with the first stage of its plan (a scene the planner cannot
        grasp is replaced by the next sample, :data:`SCENE_TRIES` in a row at most)."""
        for _ in range(SCENE_TRIES):
            scene = sample_scene(rng, self.object_kind, clutter=self.clutter, hand=self.hand, layout=self.layout)
            try:
                return scene, plan_pregrasp(scene, self.planner_config)
            except (fm2.NoPathError, GraspPlanningError):
                continue
        raise RuntimeError(f"{SCENE_TRIES} sampled scenes in a row had no feasible grasp plan")

    def _episode_context(self, pre: Pregrasp) -> TaskContext:
        """The task's view of the episode being set up (the object's start not yet known)."""
        return TaskContext(
            scene=pre.scene,
            pregrasp=pre,
            hand=self.hand,
            object_start=np.zeros(3),
            palm_tolerance=self.palm_tolerance,
            contact_tolerance=self.contact_tolerance,
            dt=self.dt,
            rng=self.np_random,
        )

    def _reward_context_for(self, goal: np.ndarray | None) -> RewardContext:
        """What the reward reads besides the goals and infos, for the episode whose desired goal is ``goal``."""
        t = self._task
        return RewardContext(
            self.distance_threshold,
            self.hand.n_fingers,
            t.tip_goals,
            t.palm_goal,
            self.gamma,
            goal,
            self._fields,
            lift_height=LIFT_HEIGHT,
        )

    def task_context(self) -> TaskContext:
        """This step's :class:`~fm2gym.envs.tasks.TaskContext`: what the task reads (after a reset)."""
        if self._context is None:
            raise RuntimeError("call reset() before task_context()")
        return replace(self._context, contacts=self.contacts, object_position=self.object_position)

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
        return episode_fields(pre, self._task.palm_arrival(self._episode_context(pre)), self._task.tip_goals)

    # --- stepping ------------------------------------------------------------------------------------------
    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        self._check_open("step")
        if np.iscomplexobj(action):
            raise ValueError(f"action must be real, got the complex values {np.asarray(action).tolist()}")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {np.asarray(action).tolist()}")
        if not self._ready:
            raise RuntimeError("call reset() before step() (no reset yet, or the last one raised)")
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
        self.object_position = sensed["object_position"]  # read once a step: the success tests use it too
        self.contacts = sensed["contacts"]
        view = ObsView(sensed, self.hand, self._fields, self._sampler)
        observation = np.concatenate([term.read(view) for term in self._terms]).astype(np.float32)
        achieved = sensed["palm_position"] if self._task.palm_goal else sensed["fingertips"].ravel()
        return {
            "observation": observation,
            "achieved_goal": np.asarray(achieved, dtype=np.float32),
            "desired_goal": self.goal.astype(np.float32),
        }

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
        info["is_success"] = bool(self._task.success(self.task_context(), obs, info))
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
        self._reward.check_infos(infos)
        reward = self._reward(ag, dg, infos, self._reward_context)
        return reward[0] if single else reward

    # --- rendering and closing -----------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        self._check_open("render")
        if self.render_mode != "rgb_array":
            return None
        c = self.camera
        # By default the camera looks at a point 5 cm above where the object started: the lift stays in view.
        target = c["target"] if c["target"] is not None else self.object_start + np.array([0.0, 0.0, 0.05])
        yaw = c["yaw"]
        opening = opening_bearing(self.scene)
        if opening is not None:  # a shelf: the camera turns with its opening, the default yaw looking straight in
            yaw += math.degrees(opening) + 90.0 - CAMERA_YAW
        return self.world.render(c["width"], c["height"], target, c["distance"], yaw, c["pitch"])

    @property
    def palm_target(self) -> np.ndarray:
        """The palm's commanded position (m)."""
        return self.robot.palm_target

    @property
    def joint_targets(self) -> np.ndarray:
        """The joints' commanded angles (F, 3; rad)."""
        return self.robot.joint_targets

    def close(self) -> None:
        """Disconnect the physics; the env can no longer be reset, stepped or rendered (closing again is fine)."""
        if not self._closed:
            self.robot.close()
        self._closed = True
        self.scene_pool = None  # its scenes' maps: megabytes each
