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
PURPOSES = ("decay", "flip", "loss", "detect", "shuffle", "match", "listen", "meet",
            "first", "second", "fields", "success", "rand")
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
    return {p: int(k) for p, k in zip(PURPOSES, sequence.generate_state(13, np.uint64))}


def threshold(p: float, scale: float = 1.0) -> int:
    return math.ceil(p * scale * 2.0 ** 53)


# -- the cells ---------------------------------------------------------------------------

class Reference:
    """M cells of ``compiled`` under ``params``, run loop by loop; each cell's success
    fields are counts (0 or 1, or a timer's 0..L)."""

    def __init__(self, compiled, params):
        self.cm, self.p = compiled, params
        self.I, self.S, self.B = compiled.I, compiled.success_fields, compiled.B
        self.t, self.L = compiled.timer_bits, compiled.timer or 1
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
        fields, success = self.initial(keys)
        alive = np.ones(M, dtype=bool)
        record = [self.count(fields, success, alive)]
        for t in range(1, p.loops + 1):
            keys = keys_of(streams[t])
            fields, success = self.physics(fields, success, keys)
            self.tick(success)
            self.home(fields, success, np.flatnonzero(alive), keys["rand"])
            self.execute(fields, success, alive, keys, p.targets_at(t, self.cm.maze.targets))
            self.communicate(fields, success, alive, keys)
            record.append(self.count(fields, success, alive))
        return record

    def initial(self, keys):
        """Field k of cell c draw c·I + k of ``fields`` below P_k; success field j set (to
        L) by the top bit of draw c·F + j of ``success`` (clear under "zero")."""
        M = self.p.cells
        fields = np.array([[below(keys["fields"], c * self.I + k, self.P[k])
                            for k in range(self.I)] for c in range(M)], dtype=np.int64)
        random = self.p.init_success == "random"
        success = np.array([[self.L * (random and draw(keys["success"], c * self.S + j) >> 63)
                             for j in range(self.S)] for c in range(M)], dtype=np.int64)
        return fields.reshape(M, self.I), success.reshape(M, self.S)

    def word(self, fields, success, c: int) -> int:
        w = 0
        for k in range(self.I):
            w = (w << self.widths[k]) | int(fields[c, k])
        for j in range(self.S):
            w = (w << self.t) | int(success[c, j])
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
            success[:] = 0
        elif p.p_decay > 0.0:
            for c in range(M):
                for j in range(self.S):
                    if uniform(keys["decay"], c * self.S + j) < p.p_decay:
                        success[c, j] = 0
        if p.p_flip > 0.0:
            for c in range(M):
                self.flip(fields, success, c, keys["flip"])
        return fields, success

    def flip(self, fields, success, c: int, key: int):
        """Cell c's B bits, each flipped on draw c·B + j of ``key`` below p_flip."""
        w = self.word(fields, success, c)
        for j in range(self.B):
            if uniform(key, c * self.B + j) < self.p.p_flip:
                w ^= 1 << (self.B - 1 - j)
        for j in range(self.S - 1, -1, -1):
            success[c, j], w = w & ((1 << self.t) - 1), w >> self.t
        for k in range(self.I - 1, -1, -1):
            fields[c, k], w = w & ((1 << self.widths[k]) - 1), w >> self.widths[k]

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
                    success[c, list(columns)] = self.L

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
        bits = max(0, p.cells.bit_length() - 11)     # 2^bits buckets, ~1 024 cells each
        for r in range(rounds):
            match, shuffle, listen, meet = (draw(keys[k], r)
                                            for k in ("match", "shuffle", "listen", "meet"))
            # Cell c draws its bucket (the top bits of draw c); the buckets in turn, each
            # its cells ascending shuffled by Fisher-Yates with the bucket's own key.
            buckets: list[list[int]] = [[] for _ in range(1 << bits)]
            for c in ids:
                buckets[draw(match, c) >> (64 - bits) if bits else 0].append(c)
            order = []
            for b, cells in enumerate(buckets):
                k = draw(shuffle, b)
                for i in range(len(cells) - 1, 0, -1):
                    j = below(k, i, i + 1)
                    cells[i], cells[j] = cells[j], cells[i]
                order += cells
            for q in range(n // 2):
                if p.rho / rounds >= 1.0 or uniform(meet, q) < p.rho / rounds:
                    self.meet(fields, success, order[2 * q], order[2 * q + 1], coin(listen, q))

    # §9: a timer counts down each tick; at the start an unsuccessful field takes a fresh
    # code, field k of cell c draw c·I + k of ``key`` below P_k.
    def tick(self, success):
        if self.cm.timer:
            success[:] = np.maximum(success - 1, 0)

    def home(self, fields, success, cells, key):
        for c in map(int, cells) if self.cm.rerandomize else ():
            for k in range(self.I):
                if success[c, self.columns[k]] == 0:
                    fields[c, k] = below(key, c * self.I + k, self.P[k])

    # docs/cell.md: field k is taken from a partner successful on it, when one is not or
    # one listens (under ``keep`` only when it is not; under ``teach`` a listener only
    # where the policies differ); with the charge a field taken loads δ (or sets the bit).
    def meet(self, fields, success, x: int, y: int, listen_x: bool):
        listens = self.cm.successful_listen
        if self.cm.rule == "teach":
            listens = listens and bool((fields[x] != fields[y]).any())
        before = success.copy()           # the rule reads the fields from before the edge
        for k in range(self.I):
            col = self.columns[k]
            sx, sy = before[x, col] > 0, before[y, col] > 0
            take_x = sy and (not sx or (listens and listen_x))
            take_y = sx and (not sy or (listens and not listen_x))
            fx, fy = fields[x, k], fields[y, k]
            fields[x, k] = fy if take_x else fx
            fields[y, k] = fx if take_y else fy
            if self.cm.charge:
                if take_x:
                    success[x, col] = self.cm.charge_load
                if take_y:
                    success[y, col] = self.cm.charge_load


def reference_history(compiled, params) -> list[tuple[int, dict[int, int]]]:
    """Per loop t = 0..T: the alive cells and their state words' counts."""
    return Reference(compiled, params).run()


# -- transit physics (docs/transit.md): a step at a time ---------------------------------

STEP_PURPOSES = ("dwell", "loss", "detect", "leftout", "match", "order", "listen", "meet",
                 "decay", "flip", "rand")


def step_keys_of(seed: int, step: int) -> dict[str, int]:
    """Step s's keys: child s of the run's seed sequence (child 0: the initial states)."""
    sequence = np.random.SeedSequence(seed, spawn_key=(step,))
    return {p: int(k) for p, k in zip(STEP_PURPOSES, sequence.generate_state(11, np.uint64))}


class TransitReference(Reference):
    """M cells of ``compiled`` under transit physics, step by step, each cell keeping the
    nodes of its current segment as a list."""

    def run(self):
        """Per record t = 0..T, (alive cells, {state word: count}, step, mean loops)."""
        p, M, maze = self.p, self.p.cells, self.cm.maze
        keys = keys_of(np.random.SeedSequence(p.seed, spawn_key=(0,)))
        fields, success = self.initial(keys)
        self.at = [maze.start] * M
        self.left, self.loops = [0] * M, [0] * M
        self.segment: list[list] = [[] for _ in range(M)]
        self.opened: list[set] = [set() for _ in range(M)]
        alive = np.ones(M, dtype=bool)
        every = p.record_every or maze.shortest_loop()
        record = [(*self.count(fields, success, alive), 0, 0.0)]
        for s in range(1, p.loops * every + 1):
            keys = step_keys_of(p.seed, s)
            targets = set(p.targets_at(-(-s // every), maze.targets))
            self.tick(success)
            arrived = self.moves(fields, success, alive, keys, targets)
            self.meetings(fields, success, alive, keys)
            self.arrivals(fields, success, arrived, keys)
            self.home(fields, success, [c for c in arrived if alive[c]], keys["rand"])
            if s % every == 0:
                ids = np.flatnonzero(alive)
                mean = float(np.mean([self.loops[c] for c in ids])) if len(ids) else 0.0
                record.append((*self.count(fields, success, alive), s, mean))
        return record

    def dwell(self, node) -> float:
        maze, p = self.cm.maze, self.p
        if p.dwell == "authors":
            return 1.0 / (len(maze.branches_of(node)) + 1)
        own = maze.p_dwell[maze.index(node)]
        return p.p_dwell if own is None else own

    # §9.1–9.3: dwell or leave; a cut ends a segment, detected against the targets now;
    # an arrival may be lost; at start the last segment is detected and the loop ends.
    def moves(self, fields, success, alive, keys, targets) -> list[int]:
        maze, p = self.cm.maze, self.p
        number = {i.node: i.number for i in self.cm.intersections}
        closes: dict = {}
        if p.credit == "scope":
            for i, m in zip(self.cm.intersections, self.cm.merge_nodes):
                closes.setdefault(m, set()).add(i.number)
        arrived = []
        for c in map(int, np.flatnonzero(alive)):
            credited: set = set()
            if self.left[c] == 0:
                u, chance = self.at[c], self.dwell(self.at[c])
                if not (chance > 0 and top53(keys["dwell"], c) < threshold(chance)):
                    k = number.get(u, 0)
                    code = int(fields[c, k - 1]) % self.P[k - 1] if k else 0
                    v = maze.branches_of(u)[code]
                    cut = k > 0 or u == maze.start or bool(self.opened[c] & closes.get(v, set()))
                    if cut and self.opened[c]:
                        hit = 1.0 - p.p_fn if targets & set(self.segment[c]) else p.p_fp
                        if top53(keys["detect"], 2 * c) < threshold(hit):
                            credited |= self.opened[c]
                    if k and p.credit == "region":
                        self.opened[c] = set()
                    if k:
                        self.opened[c].add(k)
                    self.opened[c] -= closes.get(v, set())
                    if cut:
                        self.segment[c] = []
                    self.segment[c].append(v)
                    self.at[c], self.left[c] = v, maze.lengths[maze.index(u)][code]
            if self.left[c] > 0:
                self.left[c] -= 1
                if self.left[c] == 0:
                    v = self.at[c]
                    scale = 1.0 - p.p_lost if v == maze.start else 1.0
                    if top53(keys["loss"], c) >= threshold(1.0 - self.p_lost[v], scale):
                        alive[c] = False
                        continue
                    if v == maze.start:
                        if self.opened[c]:
                            hit = 1.0 - p.p_fn if targets & set(self.segment[c]) else p.p_fp
                            if top53(keys["detect"], 2 * c + 1) < threshold(hit):
                                credited |= self.opened[c]
                        self.opened[c], self.segment[c] = set(), []
                        self.loops[c] += 1
                        arrived.append(c)
            for k in credited:
                success[c, self.columns[k - 1]] = self.L
        return arrived

    # §9.4: at each node (in node order) its alive cells meet; pairs numbered throughout.
    def meetings(self, fields, success, alive, keys):
        maze, p = self.cm.maze, self.p
        self.pair_number = -1
        for u, node in enumerate(maze.nodes):
            if p.meet == "start" and node != maze.start:
                continue
            here = [c for c in map(int, np.flatnonzero(alive))
                    if self.left[c] == 0 and self.at[c] == node]
            for x, y, listen in self.pairs_at(u, here, keys):
                self.meet(fields, success, x, y, listen)

    def pairs_at(self, u: int, ids: list[int], keys):
        """Node u's meetings in order, as (x, y, x listens)."""
        p = self.p
        if p.pairs == "matching":
            m = len(ids)
            if m % 2:
                j = below(draw(keys["leftout"], u), 0, m)
                ids[j], ids[m - 1] = ids[m - 1], ids[j]
                m -= 1
            key = draw(keys["match"], u)
            for i in range(m - 1, 0, -2):
                j = below(key, i, i)
                ids[j], ids[i - 1] = ids[i - 1], ids[j]
            pairs = [(ids[2 * q], ids[2 * q + 1]) for q in range(m // 2)]
        else:
            pairs = [(ids[i], ids[j]) for i in range(len(ids)) for j in range(i + 1, len(ids))]
            key = draw(keys["order"], u)
            for i in range(len(pairs) - 1, 0, -1):
                j = below(key, i, i + 1)
                pairs[i], pairs[j] = pairs[j], pairs[i]
        for x, y in pairs:
            self.pair_number += 1
            q = self.pair_number
            if p.p_meet >= 1.0 or uniform(keys["meet"], q) < p.p_meet:
                yield x, y, coin(keys["listen"], q)

    # §9.3: §5.1 for the cells whose loop ended, after the meetings.
    def arrivals(self, fields, success, arrived, keys):
        p = self.p
        for c in arrived:
            for j in range(self.S):
                if p.p_decay == 1.0 or (p.p_decay > 0.0
                                        and uniform(keys["decay"], c * self.S + j) < p.p_decay):
                    success[c, j] = 0
            if p.p_flip > 0.0:
                self.flip(fields, success, c, keys["flip"])


def transit_history(compiled, params):
    """Per record t = 0..T: the alive cells, their state words' counts, the step and the
    alive cells' mean loops completed."""
    return TransitReference(compiled, params).run()
