"""Regenerate the workspace masks shipped under fm2gym/assets/workspaces/: the three- and five-finger hands',
at the planner's fingertip grid spacing (``PlannerConfig.grasp_spacing``), which the expert's fingertip paths
and the environments' fingertip waves use. Shipped, a first reset does not spend up to a minute computing them.

python scripts/make_workspaces.py
"""

from pathlib import Path

from fm2gym.hand import HANDS
from fm2gym.planner import PlannerConfig
from fm2gym.workspace import file_name, finger_workspace, save

OUT = Path(__file__).resolve().parents[1] / "fm2gym" / "assets" / "workspaces"

if __name__ == "__main__":
    spacing = PlannerConfig().grasp_spacing
    written = []
    for spec in (make() for make in HANDS.values()):
        for f in range(spec.n_fingers):
            path = OUT / file_name(spec, f, spacing)
            save(finger_workspace(spec, f, spacing, cache=False), path)
            written.append(path)
            print(path)
    for old in set(OUT.glob("*.npz")) - set(written):
        old.unlink()  # masks of an earlier spec
