"""Writes the pocket maps of protocol v4 (docs/studies/protocol_v4.md) into assets/maps/pocket_vK/.

    python3 scripts/pocket_maps.py      # pocket_v1 (part 3c): three deep pockets
    python3 scripts/pocket_maps.py v2   # pocket_v2 (part 3d): pocket_v1's rooms, the pocket's depth as a factor

A pocket is three walls (a U), or five with inward lips (a C), across the straight line from the start to
the goal: the back wall centred `along` metres down that line and perpendicular to it, `width` wide, the two
arms `depth` long back toward the start. The same parameters write byte-identical files. Standard library only.
"""

import math
import os

def pocket(start, goal, along, width, depth, lip=0.0):
    ux, uy = goal[0]-start[0], goal[1]-start[1]
    L = math.hypot(ux, uy); ux, uy = ux/L, uy/L
    nx, ny = -uy, ux
    P = (start[0]+along*ux, start[1]+along*uy)
    a = (P[0]-width/2*nx, P[1]-width/2*ny); b = (P[0]+width/2*nx, P[1]+width/2*ny)
    a2 = (a[0]-depth*ux, a[1]-depth*uy); b2 = (b[0]-depth*ux, b[1]-depth*uy)
    walls = [(a, b), (a, a2), (b, b2)]
    if lip > 0:
        walls += [(a2, (a2[0]+lip*nx, a2[1]+lip*ny)), (b2, (b2[0]-lip*nx, b2[1]-lip*ny))]
    return walls, L
def fmt(p): return f"({p[0]:.2f}, {p[1]:.2f})"
import sys
FAMILY = sys.argv[1] if len(sys.argv) > 1 else "v1"
if FAMILY not in ("v1", "v2"):
    sys.exit(f"pocket_maps.py: unknown family {FAMILY!r} (v1 or v2)")
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "maps", f"pocket_{FAMILY}")

specs = {
 "pocket_v1_0": dict(boundary=[(0,0),(9,0),(9,5),(0,5)], start=(1.0,2.5), heading=0.0, goal=(8.0,2.5), along=4.8, width=3.0, depth=2.4, lip=0.0,
   extra=["Circle(center: (2.0, 4.2), radius: 0.25)"],
   desc="9 m x 5 m: a deep U-shaped pocket (3 m wide, 2.4 m deep) facing the start on the direct route, a pillar"),
 "pocket_v1_1": dict(boundary=[(0.5,0),(8.5,0),(9,5.5),(0,5.5)], start=(1.2,1.0), heading=30.0, goal=(7.8,4.6), along=4.6, width=2.8, depth=2.2, lip=0.0,
   extra=["Box(center: (7.6, 1.4), half_extents: (0.4, 0.25), rotation_deg: 25.0)"],
   desc="trapezoid 8 m / 9 m x 5.5 m: a U-shaped pocket (2.8 m wide, 2.2 m deep) facing the start across the diagonal route, a rotated box"),
 "pocket_v1_2": dict(boundary=[(0,0),(9,0),(9,5.5),(0,5.5)], start=(1.0,4.5), heading=-30.0, goal=(8.0,1.0), along=4.3, width=2.8, depth=2.0, lip=0.4,
   extra=["Circle(center: (7.0, 4.3), radius: 0.3)"],
   desc="9 m x 5.5 m: a C-shaped pocket (a U with inward lips, 2.8 m wide, 2 m deep, mouth 2 m) facing the start on the descending diagonal, a pillar"),
}
V1_HEADER = """// {name} (protocol v4, part 3c: docs/studies/protocol_v4.md): T-MAP 2 v2's one property that gave the oracle
// headroom in v4, made deeper. A pocket of walls 0.2 m thick lies across the straight line from the start to the
// goal, its back wall {along} m along that line, {width} m wide and {depth} m deep, its mouth toward the
// start{lips}, so a controller that follows the goal bearing drives into it
// and must back out; the passages around it are left wide for A* + DWA. Written by scripts/pocket_maps.py
// (python3 scripts/pocket_maps.py); the extra obstacle makes the detour less plain."""
V2_HEADER = """// {name} (protocol v4, part 3d: docs/studies/protocol_v4.md): pocket_v1_{layout}'s room, task and extra obstacle,
// with the pocket as T-MAP 2 v2's (a U, {width} m wide, no lips) and its depth a factor: {depth} m here (T-MAP 2 v2's
// is 1.6 m; pocket_v1's were 2.0-2.4 m). A pocket of walls 0.2 m thick lies across the straight line from the start
// to the goal, its back wall {along} m along that line, its mouth toward the start, so a controller that follows the
// goal bearing drives into it and must back out. Written by scripts/pocket_maps.py (python3 scripts/pocket_maps.py v2)."""
if FAMILY == "v2":
    # Part 3d's grid: depth index i (1.0, 1.3, 1.6, 1.9 m) by pocket_v1's layout j; map k = 3 i + j.
    rooms = {j: specs[f"pocket_v1_{j}"] for j in range(3)}
    specs = {}
    for i, depth in enumerate([1.0, 1.3, 1.6, 1.9]):
        for j, room in rooms.items():
            shape = room["desc"].split(":")[0]
            specs[f"pocket_v2_{3 * i + j}"] = dict(room, width=2.0, depth=depth, lip=0.0, layout=j,
                desc=f"pocket_v1_{j}'s room ({shape}) with a U-shaped pocket 2 m wide and {depth} m deep facing the start on the direct route")
    os.makedirs(OUT, exist_ok=True)
for name, s in specs.items():
    walls, L = pocket(s["start"], s["goal"], s["along"], s["width"], s["depth"], s["lip"])
    obs = [f"        Wall(from: {fmt(a)}, to: {fmt(b)}, thickness: 0.2)," for a, b in walls] + [f"        {e}," for e in s["extra"]]
    header = (V2_HEADER if FAMILY == "v2" else V1_HEADER).format(name=name, along=s["along"], width=s["width"], depth=s["depth"],
        layout=s.get("layout"), lips=", with 0.4 m lips turned inward" if s["lip"] else "")
    txt = f"""{header}
(
    name: "{name}",
    description: "{name}: {s['desc']}",
    boundary: [{', '.join(fmt(p) for p in s['boundary'])}],
    obstacles: [
{chr(10).join(obs)}
    ],
    task: Fixed(start: (x: {s['start'][0]}, y: {s['start'][1]}, heading_deg: {s['heading']}), goal: (x: {s['goal'][0]}, y: {s['goal'][1]})),
)
"""
    open(os.path.join(OUT, f"{name}.ron"), "w").write(txt)
    print(name, f"straight line {L:.2f} m")
