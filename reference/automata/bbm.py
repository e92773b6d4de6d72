"""Billiard-ball circuits on Margolus's billiard-ball automaton (chapter 10.3.3, Fig. 10.5;
Margolus 1984; Toffoli & Margolus 1987 ch. 18; the interaction gate of Fredkin & Toffoli 1982).

Cells hold a ball bit (plane 0) and a wall bit (plane 1). At Margolus phase p the blocks
start at rows and columns = p (mod 2); a particle moves towards the opposite corner of its
block, so its corner gives its direction: UL -> SE (down-right, +1 row +1 column), UR -> SW,
LL -> NE, LR -> NW. A ball is two particles one behind the other on its diagonal, 2 cells
apart (the balls of Golly's BBM pattern and of Margolus's construction); it moves one cell a
step in each axis.

The interaction gate: ball A on the line r - c = kA moving SE, ball B on r + c = kB moving NE,
aimed to meet. Alone, each goes straight on (A and not B, not A and B); together they
collide and both leave deflected, displaced from the straight paths (A and B, twice). A stream
of balls `spacing` steps apart feeds one input bit per slot. With B always 1 the straight B
output is NOT A (the chapter: "if one of the streams of balls is continuous it generates the
NOT function of the other input").

The two upper outputs (moving NE) are turned by a mirror -- a wall two cells thick, stable
under both partitions -- into SE, so that all four outputs leave as one bus of parallel SE
lines. A NE line r + c = L reflected by a horizontal wall whose lowest row is rw leaves on the
SE line r - c = 2 rw + 3 - L, two steps behind free flight (the front particle turns back at
the wall and the pair re-forms one cell out; found by running the rule, and used here to
place the channels: if it were wrong the balls would miss them).
"""
from __future__ import annotations

import numpy as np

HEAD_GAP = 9  # rows between the heads of A and B (the rows of A and B mirror about R = 2 ra + 9)
MIRROR_ROW = 4  # the lowest row of the mirror (rows 3 and 4)


def ball(cells, head, direction):
    """Put a ball with its front particle at `head` (r, c), moving 'SE' or 'NE'."""
    r, c = head
    dr = 1 if direction == "SE" else -1
    cells[r, c] |= 1
    cells[r - 2 * dr, c - 2] |= 1


def wall(cells, rows, cols):
    """A wall strip (plane 1) over rows x cols (slices)."""
    cells[rows, cols] |= 2


def interaction_gate(a_bits, b_bits, spacing: int, margin: int = 8):
    """(cells (ny, nx) uint8, info) for streams a_bits, b_bits (lists of 0/1, equal length) at
    Margolus phase 0. info: channels {name: SE line r - c} of the output bus, read_step (a
    step at which every output has left the gate and the mirror), column0 (the head column of
    slot 0 in free flight at step 0), spacing, axis R (the layout mirrors about row R / 2)."""
    n = len(a_bits)
    ra = MIRROR_ROW + 4 + spacing * (n - 1) + margin  # A's front ball, below the mirror
    ra += ra % 2
    ca = 2 * margin + spacing * (n - 1)
    kA, kB = ra - ca, ra + HEAD_GAP + ca
    # the last slot meets at about step spacing (n - 1) + 5; its upper outputs then climb
    # ra rows to the mirror and come down clear of it
    read = spacing * (n - 1) + ra + 2 * margin + 8
    ny = ra + HEAD_GAP + 2 + read + margin
    nx = ca + read + 2 * margin
    ny, nx = ny + ny % 2, nx + (-nx) % 64
    cells = np.zeros((ny, nx), np.uint8)
    for k, (a, b) in enumerate(zip(a_bits, b_bits)):
        c = ca - spacing * k
        if a:
            ball(cells, (ra - spacing * k, c), "SE")
        if b:
            ball(cells, (ra + HEAD_GAP + spacing * k, c), "NE")
    wall(cells, slice(MIRROR_ROW - 1, MIRROR_ROW + 1), slice(ca - ca % 2, kB + 2 * margin + 1))
    turn = 2 * MIRROR_ROW + 3
    channels = {"a_and_not_b": kA, "a_and_b_lower": kA + 2,
                "not_a_and_b": turn - kB, "a_and_b_upper": turn - (kB - 2)}
    return cells, dict(channels=channels, read_step=int(read), column0=int(ca), spacing=int(spacing),
                       axis=int(2 * ra + HEAD_GAP))


def mirror(spacing: int = 16, margin: int = 8):
    """A single ball moving NE towards a mirror; it leaves SE on r - c = 2 rw + 3 - L."""
    cells = np.zeros((64, 128), np.uint8)
    head = (25, 2 * margin)  # a NE ball sits at the LL corner (odd row, even column) at phase 0
    ball(cells, head, "NE")
    wall(cells, slice(MIRROR_ROW - 1, MIRROR_ROW + 1), slice(2, 126))
    line = 2 * MIRROR_ROW + 3 - (head[0] + head[1])
    return cells, dict(channels={"reflected": line}, read_step=60, column0=head[1], spacing=spacing,
                       axis=0)
