"""The stepping order of a system's units under Gauss-Seidel, from its connections and
each output's direct feedthrough (ModelStructure/Outputs), and the order of the
initialization exchange; a loop of connections that all have direct feedthrough (an
algebraic loop) is refused, naming it. A loop through an output without direct
feedthrough is ordered by the connections with feedthrough, and its other connections
carry the value of the communication point (:func:`exchanged_at_points`)."""
from __future__ import annotations

import heapq
from typing import Mapping, Sequence

from .resolve import ResolvedSystem

__all__ = ["stepping_order", "exchanged_at_points"]


def _precedence(system: ResolvedSystem, feedthrough_only: bool):
    """Edges a -> b (a steps before b) with the connection that implies each."""
    edges: dict[str, dict[str, list]] = {n: {} for n in system.fmus}
    self_loops = []
    for link in system.links:
        a, b = link.src_fmu, link.dst_fmu
        if link.feedthrough:
            if a == b:
                self_loops.append(link)
                continue
            edges[a].setdefault(b, []).append(("ft", link))
        elif not feedthrough_only and a != b:
            edges[b].setdefault(a, []).append(("state", link))
    return edges, self_loops


def _toposort(names: Sequence[str], edges: Mapping[str, Mapping[str, list]]):
    rank = {n: i for i, n in enumerate(names)}
    indeg = {n: 0 for n in names}
    for a in names:
        for b in edges[a]:
            indeg[b] += 1
    ready = [rank[n] for n in names if indeg[n] == 0]
    heapq.heapify(ready)
    out = []
    while ready:
        n = names[heapq.heappop(ready)]
        out.append(n)
        for b in edges[n]:
            indeg[b] -= 1
            if indeg[b] == 0:
                heapq.heappush(ready, rank[b])
    rest = [n for n in names if n not in set(out)]
    return out, rest


def _find_cycle(rest: Sequence[str], edges: Mapping[str, Mapping[str, list]]) -> list[str]:
    rest_set = set(rest)
    preds: dict[str, list[str]] = {n: [] for n in rest}
    for a in rest:
        for b in edges[a]:
            if b in rest_set:
                preds[b].append(a)
    # every node left by Kahn's algorithm has a predecessor among them: walk back
    seen: dict[str, int] = {}
    path: list[str] = []
    n = rest[0]
    while n not in seen:
        seen[n] = len(path)
        path.append(n)
        n = sorted(preds[n], key=list(rest).index)[0]
    cycle = path[seen[n]:]
    cycle.reverse()         # walking back gives the reversed order
    # start the cycle at its first FMU in scenario order
    i = min(range(len(cycle)), key=lambda j: list(rest).index(cycle[j]))
    return cycle[i:] + cycle[:i]


def stepping_order(system: ResolvedSystem, algorithm: str = "gauss-seidel") -> tuple[list[str], list[str]]:
    """(stepping order, initialization exchange order) of the FMUs.

    Raises a ScenarioError naming the loop when Gauss-Seidel cannot order them.
    """
    names = list(system.fmus)
    sc = system.scenario
    where = f" in variant '{system.variant}'" if system.variant else ""
    ft_edges, self_loops = _precedence(system, feedthrough_only=True)
    init_order, init_rest = _toposort(names, ft_edges)
    if init_rest or self_loops:
        init_order = names
    if algorithm == "jacobi":
        return names, init_order
    if self_loops:
        link = self_loops[0]
        raise sc.error("connections", f"algebraic loop {link.src_fmu} -> {link.src_fmu} cannot be "
                                      f"ordered{where} ({link.src_fmu}.{link.src.name} -> "
                                      f"{link.dst_fmu}.{link.dst.name} has direct feedthrough)")
    edges, _ = _precedence(system, feedthrough_only=False)
    order, rest = _toposort(names, edges)
    if not rest:
        return order, init_order
    if not init_rest:
        # A loop through an output without direct feedthrough: no order lets every unit
        # sample such an output before its source steps, so those connections carry the
        # value of the communication point (exchanged_at_points), and the order follows the
        # connections with direct feedthrough alone, which have no loop.
        return init_order, init_order
    cycle = _find_cycle(init_rest, ft_edges)
    steps = list(zip(cycle, cycle[1:] + cycle[:1]))
    conns = ", ".join(f"{l.src_fmu}.{l.src.name} -> {l.dst_fmu}.{l.dst.name}"
                      for l in (ft_edges[a][b][0][1] for a, b in steps))
    loop = " -> ".join(cycle + cycle[:1])
    raise sc.error("connections", f"algebraic loop {loop} cannot be ordered{where} (all of "
                                  f"these outputs have direct feedthrough: {conns})")


def exchanged_at_points(system: ResolvedSystem, order: Sequence[str]) -> list:
    """The connections from an output without direct feedthrough whose source steps before
    their destination in ``order``: under Gauss-Seidel they carry the source's value at the
    communication point t, as every such connection does, not the one at t + h."""
    rank = {n: i for i, n in enumerate(order)}
    return [link for link in system.links
            if not link.feedthrough and link.src_fmu != link.dst_fmu and rank[link.src_fmu] < rank[link.dst_fmu]]
