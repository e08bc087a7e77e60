"""Plain NumPy reference of the SOIAM memory layer (paper Sec. 4.1, docs/design.md step table).

One input at a time, loops over nodes, no caches and no vectorisation tricks: a reader
checks it against the paper line by line, and the tests check `soiam_jax.memory` against it.
Slots are chosen as in the JAX version (lowest free slot) so the two can be compared
node by node.
"""

from __future__ import annotations

import numpy as np


class ReferenceSOIAM:
    def __init__(self, capacity, dim, age_max=50, et_max=100, neighbor_rate=100.0,
                 density_guard=0.0, literal_win_count=False, idle_et=False, cleanup_period=1):
        self.capacity, self.dim = capacity, dim
        self.age_max, self.et_max = age_max, et_max
        self.neighbor_rate, self.density_guard = neighbor_rate, density_guard
        self.literal_win_count, self.idle_et = literal_win_count, idle_et
        self.cleanup_period = cleanup_period
        self.inputs = 0  # finite inputs seen
        self.W = np.zeros((capacity, dim))
        self.alive = [False] * capacity
        self.M = [0] * capacity
        self.et = [0] * capacity
        self.edges = {}  # frozenset({i, j}) -> age
        self.overflows = 0

    # -- helpers -----------------------------------------------------------------------
    def nodes(self):
        return [i for i in range(self.capacity) if self.alive[i]]

    def neighbours(self, i):
        return sorted(j for key in self.edges if i in key for j in key if j != i)

    def dist(self, a, b):
        return float(np.linalg.norm(np.asarray(a, float) - np.asarray(b, float)))

    def threshold(self, i):
        """Eq. 12: max distance to neighbours, else min distance to any other node."""
        nbrs = self.neighbours(i)
        if nbrs:
            return max(self.dist(self.W[i], self.W[j]) for j in nbrs)
        others = [j for j in self.nodes() if j != i]
        if not others:
            return np.inf
        return min(self.dist(self.W[i], self.W[j]) for j in others)

    def insert(self, x):
        free = [i for i in range(self.capacity) if not self.alive[i]]
        i = free[0]
        self.W[i] = x
        self.alive[i] = True
        self.M[i] = 1
        self.et[i] = 0
        return i

    # -- one input -----------------------------------------------------------------------
    def step(self, x):
        """Returns 'rejected', 'inserted', 'overflow' or 'learned'."""
        x = np.asarray(x, float)
        if not np.all(np.isfinite(x)):
            return "rejected"
        self.inputs += 1
        nodes = self.nodes()
        if len(nodes) < 2:  # step 1
            self.insert(x)
            return "inserted"

        # Step 3: winner and second winner (nearest = arg min).
        by_distance = sorted(nodes, key=lambda i: (self.dist(x, self.W[i]), i))
        s1, s2 = by_distance[0], by_distance[1]
        needs_node = (self.dist(x, self.W[s1]) > self.threshold(s1)
                      or self.dist(x, self.W[s2]) > self.threshold(s2))
        full = len(nodes) == self.capacity
        if needs_node and not full:  # step 4, then back to step 2
            if self.literal_win_count:
                self.M[s1] += 1
            self.insert(x)
            if self.cleanup_period > 1 and self.inputs % self.cleanup_period == 0:
                self.remove_isolated()  # SOINN's periodic clean-up runs on insertions too
            return "inserted"
        if needs_node:
            self.overflows += 1

        self.M[s1] += 1  # step 3, Eq. 3
        self.edges[frozenset((s1, s2))] = 0  # step 5 (create or reset)
        for j in self.neighbours(s1):  # step 6
            self.edges[frozenset((s1, j))] += 1
        for i in self.nodes():  # step 7
            self.et[i] += 1
        if self.idle_et:
            self.et[s1] = 0
        # Step 8: neighbours after steps 5-6.
        rate = 1.0 / (self.neighbor_rate * self.M[s1])
        for j in self.neighbours(s1):
            self.W[j] = self.W[j] + rate * (x - self.W[j])
        self.W[s1] = self.W[s1] + (x - self.W[s1]) / self.M[s1]
        for j in self.neighbours(s1):  # step 9
            if self.edges[frozenset((s1, j))] > self.age_max:
                del self.edges[frozenset((s1, j))]
        # Step 10: nodes with <= 1 neighbour and et over the limit (every k-th input).
        if self.inputs % self.cleanup_period == 0:
            self.remove_isolated()
        return "overflow" if needs_node else "learned"

    def remove_isolated(self):
        """Step 10: delete nodes with <= 1 neighbour whose et is over et_max."""
        alive = self.nodes()
        mean_m = sum(self.M[i] for i in alive) / len(alive)
        degree = {i: 0 for i in alive}
        for key in self.edges:
            for j in key:
                degree[j] += 1
        doomed = []
        for i in alive:
            deg = degree[i]
            if deg <= 1 and self.et[i] > self.et_max:
                kept = self.density_guard > 0 and deg == 1 and self.M[i] >= self.density_guard * mean_m
                if not kept:
                    doomed.append(i)
        for i in doomed:
            self.alive[i] = False
            for key in [k for k in self.edges if i in k]:
                del self.edges[key]

    # -- views for comparison -----------------------------------------------------------
    def live_weights(self):
        return {i: self.W[i].copy() for i in self.nodes()}

    def edge_set(self):
        return {tuple(sorted(k)): age for k, age in self.edges.items()}

    def partition(self):
        """Clusters as a set of frozensets of slots (connected components)."""
        seen, parts = set(), set()
        for i in self.nodes():
            if i in seen:
                continue
            stack, comp = [i], set()
            while stack:
                j = stack.pop()
                if j in comp:
                    continue
                comp.add(j)
                stack.extend(self.neighbours(j))
            seen |= comp
            parts.add(frozenset(comp))
        return parts
