#!/usr/bin/env python3
"""Write generalisation maps (maps/generalisation/*.map) and their scenarios.

The static maps are layouts that a distance-guided planner finds hard: U-traps,
cul-de-sacs, a bug trap, pockets, a comb, a spiral, a zigzag, rooms, a maze, an open
field. The dynamic ones (`dyn-*`) are the rooms, corridors and aisles that the patrols of
experiments/generalisation/dyn-*.toml drive in; their first designed pair is the
experiment's start and goal. Every scenario lists designed start/goal pairs first (across
the trap, or the experiment's), then random pairs;
optimal lengths come from the Dijkstra of tools/make_scen.py (octile, no corner
cutting), independent of amrlab's A*. Deterministic: `tools/make_generalisation.py`
rewrites the same files.
"""
import os, random, sys

sys.path.insert(0, os.path.dirname(__file__))
from make_scen import dijkstra  # noqa: E402  (plain Dijkstra, no amrlab code)

OUT = os.path.join(os.path.dirname(__file__), '..', 'maps', 'generalisation')


class Map:
    def __init__(self, w, h):
        self.w, self.h = w, h
        self.free = [[True] * w for _ in range(h)]

    def block(self, x0, y0, x1, y1):
        """Block the rectangle [x0, x1] x [y0, y1] (inclusive)."""
        for y in range(max(0, y0), min(self.h, y1 + 1)):
            for x in range(max(0, x0), min(self.w, x1 + 1)):
                self.free[y][x] = False

    def clear(self, x0, y0, x1, y1):
        for y in range(max(0, y0), min(self.h, y1 + 1)):
            for x in range(max(0, x0), min(self.w, x1 + 1)):
                self.free[y][x] = True


def u_trap():
    m = Map(48, 32)
    # A U opening toward the start (west), across the straight line to the goal.
    m.block(18, 6, 32, 7)
    m.block(18, 24, 32, 25)
    m.block(31, 6, 32, 25)
    return m, [((3, 16), (44, 16)), ((24, 15), (44, 15)), ((3, 4), (44, 26)), ((44, 16), (3, 16))]


def cul_de_sacs():
    m = Map(56, 36)
    # A wall across the map with its opening at the bottom; on the start's side five
    # corridors run toward the goal and end blind at the wall.
    m.block(34, 0, 35, 30)
    for k in range(5):
        y = 3 + 6 * k
        m.block(12, y, 33, y)
        m.block(12, y + 4, 33, y + 4)
    return m, [((4, 5), (50, 5)), ((16, 11), (50, 18)), ((4, 33), (50, 2)), ((50, 5), (4, 17))]


def bug_trap():
    m = Map(44, 44)
    # A cup around the start, its mouth facing away from the goal, with lips turned in.
    m.block(10, 10, 33, 11)
    m.block(10, 32, 33, 33)
    m.block(32, 10, 33, 33)
    m.block(10, 10, 11, 17)
    m.block(10, 26, 11, 33)
    m.block(12, 17, 18, 18)
    m.block(12, 25, 18, 26)
    return m, [((26, 21), (41, 21)), ((20, 14), (41, 40)), ((26, 28), (2, 2)), ((41, 21), (26, 21))]


def pockets():
    m = Map(60, 36)
    # C-shaped pockets that open toward the start, staggered across the way.
    for (x, y) in [(14, 4), (14, 22), (28, 13), (42, 4), (42, 22)]:
        m.block(x, y, x + 7, y)
        m.block(x, y + 9, x + 7, y + 9)
        m.block(x + 7, y, x + 8, y + 9)
    return m, [((3, 18), (56, 18)), ((3, 8), (56, 27)), ((18, 26), (56, 9)), ((56, 18), (3, 18))]


def comb():
    m = Map(56, 36)
    # A spine with teeth toward the start; the slots between the teeth are dead ends and
    # the way around is past the spine's bottom end.
    m.block(36, 0, 37, 31)
    for y in range(2, 31, 4):
        m.block(24, y, 35, y)
    return m, [((6, 16), (50, 16)), ((30, 12), (50, 4)), ((6, 2), (50, 30)), ((50, 16), (30, 20))]


def spiral():
    m = Map(41, 41)
    # One wall wound inward, four cells between turns (3-cell corridors): the only way
    # from the centre out winds around it four times.
    lo, hi = 2, 38
    x, y = lo, lo
    pts = [(x, y)]
    step = 0
    while hi - lo >= 4:
        if step % 4 == 0:
            x = hi
        elif step % 4 == 1:
            y = hi
        elif step % 4 == 2:
            x = lo
        else:
            lo += 4
            y = lo
            hi -= 4
        pts.append((x, y))
        if step % 4 == 3:
            x = lo - 4
        step += 1
    for (ax, ay), (bx, by) in zip(pts, pts[1:]):
        m.block(min(ax, bx), min(ay, by), max(ax, bx), max(ay, by))
    return m, [((20, 20), (0, 40)), ((20, 20), (40, 0)), ((0, 0), (20, 20)), ((12, 20), (40, 40))]


def zigzag():
    m = Map(56, 32)
    # Walls alternately from the top and the bottom: one serpentine way.
    for k, x in enumerate(range(8, 52, 8)):
        if k % 2 == 0:
            m.block(x, 0, x + 1, 25)
        else:
            m.block(x, 6, x + 1, 31)
    return m, [((3, 16), (53, 16)), ((3, 2), (53, 29)), ((12, 28), (44, 3)), ((53, 16), (3, 16))]


def rooms():
    m = Map(49, 49)
    # 4 x 4 rooms of 11 x 11 with 1-cell walls and one or two doors per wall (fixed).
    for k in range(5):
        m.block(12 * k, 0, 12 * k, 48)
        m.block(0, 12 * k, 48, 12 * k)
    rnd = random.Random(7)
    for i in range(4):
        for j in range(4):
            x, y = 12 * i, 12 * j
            if i < 3:  # door in the east wall
                d = rnd.randrange(2, 10)
                m.clear(x + 12, y + d, x + 12, y + d + 1)
            if j < 3:  # door in the south wall
                d = rnd.randrange(2, 10)
                m.clear(x + d, y + 12, x + d + 1, y + 12)
    return m, [((6, 6), (42, 42)), ((42, 6), (6, 42)), ((6, 42), (42, 18)), ((30, 30), (6, 6))]


def maze():
    m = Map(41, 41)
    # A perfect maze of 2-cell corridors carved by a seeded depth-first search.
    m.block(0, 0, 40, 40)
    cells = 13  # 13 x 13 cells, each 2 x 2 with a 1-cell wall: 1 + 13 * 3 = 40
    rnd = random.Random(3)
    seen = {(0, 0)}
    stack = [(0, 0)]
    def carve(i, j):
        m.clear(1 + 3 * i, 1 + 3 * j, 2 + 3 * i, 2 + 3 * j)
    carve(0, 0)
    while stack:
        i, j = stack[-1]
        nexts = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                 if 0 <= i + di < cells and 0 <= j + dj < cells and (i + di, j + dj) not in seen]
        if not nexts:
            stack.pop()
            continue
        a, b = rnd.choice(nexts)
        carve(a, b)
        m.clear(1 + 3 * min(i, a), 1 + 3 * min(j, b), 2 + 3 * max(i, a), 2 + 3 * max(j, b))
        seen.add((a, b))
        stack.append((a, b))
    return m, [((1, 1), (38, 38)), ((38, 1), (1, 38)), ((19, 19), (1, 1)), ((38, 38), (19, 1))]


def open_field():
    m = Map(48, 48)
    rnd = random.Random(11)
    for _ in range(14):
        x, y = rnd.randrange(4, 42), rnd.randrange(4, 42)
        m.block(x, y, x + rnd.randrange(0, 3), y + rnd.randrange(0, 3))
    return m, [((2, 2), (45, 45)), ((2, 45), (45, 2)), ((2, 24), (45, 24)), ((24, 2), (24, 45))]


def corridor_pockets():
    m = Map(42, 20)
    # A 3-cell corridor (rows 8-10): a robot and a patrol on its centre row cannot pass
    # (0.10 m apart at most, the sum of their radii), so the robot must duck into a 3 x 3
    # side pocket, alternately north and south, whose far rows are 3 and 4 cells (0.15 and
    # 0.20 m at 0.05 m a cell) off the centre row.
    m.block(0, 0, 41, 19)
    m.clear(0, 8, 41, 10)
    for k, x in enumerate((8, 16, 24, 32)):
        if k % 2 == 0:
            m.clear(x, 5, x + 2, 7)
        else:
            m.clear(x, 11, x + 2, 13)
    return m, [((1, 9), (40, 9)), ((40, 9), (1, 9)), ((9, 6), (33, 12))]


def door_sweep():
    m = Map(36, 24)
    # Two rooms joined by one 3-cell door (rows 11-13 of the wall at column 18); no other
    # way round, and a diagonal patrol line through the door's middle cell.
    m.block(18, 0, 18, 23)
    m.clear(18, 11, 18, 13)
    return m, [((3, 12), (33, 12)), ((33, 12), (3, 12)), ((3, 3), (33, 21))]


def open_room():
    m = Map(40, 24)
    # One open room: what is hard is the traffic of five patrols, not the walls.
    return m, [((2, 12), (37, 12)), ((37, 12), (2, 12)), ((2, 2), (37, 21))]


def warehouse():
    m = Map(43, 28)
    # Shelf blocks 7 x 2 in a 4 x 5 array: five main aisles (3 cells, east-west) and five
    # cross aisles (3 cells, north-south, the outer two along the walls).
    for i in range(4):
        for j in range(5):
            x, y = 3 + 10 * i, 3 + 5 * j
            m.block(x, y, x + 6, y + 1)
    return m, [((1, 1), (41, 26)), ((41, 26), (1, 1)), ((41, 1), (1, 26))]


MAPS = [('u-trap', u_trap), ('cul-de-sacs', cul_de_sacs), ('bug-trap', bug_trap),
        ('pockets', pockets), ('comb', comb), ('spiral', spiral), ('zigzag', zigzag),
        ('rooms', rooms), ('maze', maze), ('open-field', open_field),
        ('dyn-corridor-pockets-42x20', corridor_pockets), ('dyn-door-sweep-36x24', door_sweep),
        ('dyn-open-40x24', open_room), ('dyn-warehouse-43x28', warehouse)]
RANDOM_PAIRS = 4


def main():
    os.makedirs(OUT, exist_ok=True)
    for name, make in MAPS:
        m, pairs = make()
        fname = f'{name}.map'
        with open(os.path.join(OUT, fname), 'w') as f:
            f.write(f'type octile\nheight {m.h}\nwidth {m.w}\nmap\n')
            for row in m.free:
                f.write(''.join('.' if c else '@' for c in row) + '\n')
        rnd = random.Random(name)
        free = [(x, y) for y in range(m.h) for x in range(m.w) if m.free[y][x]]
        rows = []
        for s, g in pairs:
            assert m.free[s[1]][s[0]] and m.free[g[1]][g[0]], (name, s, g)
            rows.append((s, g))
        while len(rows) < len(pairs) + RANDOM_PAIRS:
            s, g = rnd.choice(free), rnd.choice(free)
            if s != g:
                rows.append((s, g))
        with open(os.path.join(OUT, fname + '.scen'), 'w') as f:
            f.write('version 1\n')
            for s, g in rows:
                d = dijkstra(m.w, m.h, m.free, s).get(g)
                assert d is not None, (name, s, g)
                f.write(f'{int(d // 4)}\t{fname}\t{m.w}\t{m.h}\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t{d:.8f}\n')


if __name__ == '__main__':
    main()
