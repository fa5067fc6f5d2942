"""Regenerate the hand URDFs and the cylinder hull under fm2gym/assets/ from their definitions.

python scripts/make_urdf.py
"""

from pathlib import Path

from fm2gym.hand import HANDS
from fm2gym.urdf import cylinder_hull_obj, hand_urdf

ASSETS = Path(__file__).resolve().parents[1] / "fm2gym" / "assets"

if __name__ == "__main__":
    ASSETS.mkdir(exist_ok=True)
    for spec in (make() for make in HANDS.values()):
        path = ASSETS / f"{spec.name}.urdf"
        path.write_text(hand_urdf(spec))
        print(path)
    hull = ASSETS / "cylinder_hull.obj"
    hull.write_text(cylinder_hull_obj())
    print(hull)
