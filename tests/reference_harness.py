"""The reference harness: docs/ensemble.md's loop and random stream, written plainly.

Python integers for the counter-based stream, numpy arrays for the cells, the compiler's
own walks and segments, one cell at a time: no numba, no threads, nothing shared with the
engine but the compiled maze and the parameters. The fast harness must give the same
history for a seed (``tests/test_sim_reference.py``); this file is the pin of the
semantics, and is to be read beside docs/ensemble.md ("One loop", "Randomness").
"""

from __future__ import annotations

import math

import numpy as np

MASK = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15
PURPOSES = ("decay", "flip", "loss", "detect", "leftout", "match", "listen", "meet",
            "first", "second", "fields", "success")
ONE = 1 << 53                      # a probability p is the threshold ⌈p·2^53⌉


# -- the stream: draw i of key k is mix(k XOR (i + 1)·γ) -------------------------------

def mix(z: int) -> int:
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def draw(key: int, i: int) -> int:
    return mix(key ^ (((i + 1) * GAMMA) & MASK))


def top53(key: int, i: int) -> int:
    """Draw i as k of the uniform k·2^-53."""
    return draw(key, i) >> 11


def uniform(key: int, i: int) -> float:
    return top53(key, i) * 2.0 ** -53


def below(key: int, i: int, n: int) -> int:
    """Lemire's multiply-and-reject: the high word of x·n, a rejected x mixed again."""
    x, threshold = draw(key, i), (2 ** 64 - n) % n
    while (x * n) & MASK < threshold:
        x = mix(x ^ GAMMA)
    return (x * n) >> 64


def coin(key: int, i: int) -> bool:
    return bool((draw(key, i >> 6) >> (i & 63)) & 1)


def keys_of(sequence: np.random.SeedSequence) -> dict[str, int]:
    return {p: int(k) for p, k in zip(PURPOSES, sequence.generate_state(12, np.uint64))}


def threshold(p: float, scale: float = 1.0) -> int:
    return math.ceil(p * scale * 2.0 ** 53)


# -- the cells ---------------------------------------------------------------------------

class Reference:
    """M cells of ``compiled`` under ``params``, run loop by loop."""

    def __init__(self, compiled, params):
        self.cm, self.p = compiled, params
        self.I, self.S, self.B = compiled.I, compiled.success_bits, compiled.B
        self.P = [i.P for i in compiled.intersections]
        self.widths = [i.bits for i in compiled.intersections]
        self.columns = compiled.success_columns
        self.slots = compiled.detection_slots(params.credit)
        self.p_lost = dict(zip(compiled.maze.nodes, compiled.maze.p_lost))
        self._walks: dict = {}

    def run(self) -> list[tuple[int, dict[int, int]]]:
        """Per loop t = 0..T, (alive cells, {state word: count})."""
        p, M = self.p, self.p.cells
        streams = np.random.SeedSequence(p.seed).spawn(p.loops + 1)
        keys = keys_of(streams[0])
        fields = np.array([[below(keys["fields"], c * self.I + k, self.P[k])
                            for k in range(self.I)] for c in range(M)], dtype=np.int64)
        random = p.init_success == "random"
        success = np.array([[random and bool(draw(keys["success"], c * self.S + j) >> 63)
                             for j in range(self.S)] for c in range(M)], dtype=bool)
        success = success.reshape(M, self.S)
        alive = np.ones(M, dtype=bool)
        record = [self.count(fields, success, alive)]
        for t in range(1, p.loops + 1):
            keys = keys_of(streams[t])
            fields, success = self.physics(fields, success, keys)
            self.execute(fields, success, alive, keys, p.targets_at(t, self.cm.maze.targets))
            self.communicate(fields, success, alive, keys)
            record.append(self.count(fields, success, alive))
        return record

    def word(self, fields, success, c: int) -> int:
        w = 0
        for k in range(self.I):
            w = (w << self.widths[k]) | int(fields[c, k])
        for j in range(self.S):
            w = (w << 1) | int(success[c, j])
        return w

    def count(self, fields, success, alive) -> tuple[int, dict[int, int]]:
        tally: dict[int, int] = {}
        for c in np.flatnonzero(alive):
            w = self.word(fields, success, c)
            tally[w] = tally.get(w, 0) + 1
        return int(alive.sum()), tally

    # §5.1: decay, then flips of the B bits (bit 0 the state word's most significant).
    def physics(self, fields, success, keys):
        M, p = len(fields), self.p
        if p.p_decay == 1.0:
            success[:] = False
        elif p.p_decay > 0.0:
            for c in range(M):
                for j in range(self.S):
                    if uniform(keys["decay"], c * self.S + j) < p.p_decay:
                        success[c, j] = False
        if p.p_flip > 0.0:
            for c in range(M):
                w = self.word(fields, success, c)
                for j in range(self.B):
                    if uniform(keys["flip"], c * self.B + j) < p.p_flip:
                        w ^= 1 << (self.B - 1 - j)
                for j in range(self.S - 1, -1, -1):
                    success[c, j], w = bool(w & 1), w >> 1
                for k in range(self.I - 1, -1, -1):
                    fields[c, k], w = w & ((1 << self.widths[k]) - 1), w >> self.widths[k]
        return fields, success

    def walk(self, codes: tuple[int, ...], targets: frozenset):
        """(survival threshold, [(detection threshold, credited columns)] per slot)."""
        key = (codes, targets)
        if key not in self._walks:
            cm, p = self.cm, self.p
            walk = cm.walk(cm.policy_word(codes))
            keep = 1.0
            for node in walk.nodes:
                keep *= 1.0 - self.p_lost[node]
            survive = 0 if walk.trapped else threshold(keep, 1.0 - p.p_lost)
            credited = [s for s in cm.segments(walk, p.credit) if s.credit]
            slots = [(0, ())] * self.slots
            for s, segment in enumerate(credited):
                at = segment.credit[0] - 1 if p.credit == "region" else s
                hit = 1.0 - p.p_fn if targets & set(segment.nodes) else p.p_fp
                slots[at] = (threshold(hit), tuple(self.columns[k - 1]
                                                   for k in segment.credit))
            self._walks[key] = survive, slots
        return self._walks[key]

    # §5.2: each alive cell's walk from its codes mod P; loss, then one draw a slot.
    def execute(self, fields, success, alive, keys, targets):
        for c in map(int, np.flatnonzero(alive)):
            codes = tuple(int(fields[c, k]) % self.P[k] for k in range(self.I))
            survive, slots = self.walk(codes, frozenset(targets))
            if top53(keys["loss"], c) >= survive:
                alive[c] = False
                continue
            for s, (hit, columns) in enumerate(slots):
                if top53(keys["detect"], c * self.slots + s) < hit:
                    success[c, list(columns)] = True

    # §5.3: the matching's rounds or the sequential pairs; a coin says who listens.
    def communicate(self, fields, success, alive, keys):
        ids = [int(c) for c in np.flatnonzero(alive)]
        n, p = len(ids), self.p
        if p.rho == 0.0 or n < 2:
            return
        if p.scheduler == "sequential":
            for i in range(math.floor(p.rho * n / 2 + 0.5)):
                first = below(keys["first"], i, n)
                second = below(keys["second"], i, n - 1)
                second += second >= first
                self.meet(fields, success, ids[first], ids[second], coin(keys["listen"], i))
            return
        rounds = math.ceil(p.rho)
        for r in range(rounds):
            leftout, match, listen, meet = (draw(keys[k], r)
                                            for k in ("leftout", "match", "listen", "meet"))
            m = n
            if m % 2:
                j = below(leftout, 0, m)
                ids[j], ids[m - 1] = ids[m - 1], ids[j]
                m -= 1
            for i in range(m - 1, 0, -2):
                j = below(match, i, i)
                ids[j], ids[i - 1] = ids[i - 1], ids[j]
            for q in range(m // 2):
                if p.rho / rounds >= 1.0 or uniform(meet, q) < p.rho / rounds:
                    self.meet(fields, success, ids[2 * q], ids[2 * q + 1], coin(listen, q))

    # docs/cell.md: field k is taken from a partner whose success bit k is set, when one's
    # own is clear or one listens (under ``keep`` only when it is clear).
    def meet(self, fields, success, x: int, y: int, listen_x: bool):
        listens = self.cm.successful_listen
        for k in range(self.I):
            col = self.columns[k]
            sx, sy = success[x, col], success[y, col]
            take_x = sy and (not sx or (listens and listen_x))
            take_y = sx and (not sy or (listens and not listen_x))
            fx, fy = fields[x, k], fields[y, k]
            fields[x, k] = fy if take_x else fx
            fields[y, k] = fx if take_y else fy


def reference_history(compiled, params) -> list[tuple[int, dict[int, int]]]:
    """Per loop t = 0..T: the alive cells and their state words' counts."""
    return Reference(compiled, params).run()
