"""The project's import structure, read by grimp from the source (nothing is imported).

No import cycle between any two modules of plant_sim, autopilot, hfa_bus and gcs_tools
(imports under ``TYPE_CHECKING`` count: a cycle that only the type checker sees is still one
module that cannot be read without the other), and the layering the project keeps:

- plant_sim and autopilot never import each other; both stand on hfa_bus, the bus contract;
- hfa_bus imports neither of them;
- gcs_tools speaks MAVLink only: it imports none of plant_sim, autopilot and hfa_bus;
- in autopilot.mavlink only the modules that construct the endpoint import ``endpoint``: the
  handlers reach it through ``autopilot.mavlink.context``.
"""

from __future__ import annotations

import grimp
import pytest

PACKAGES = ("plant_sim", "autopilot", "hfa_bus", "gcs_tools")
FORBIDDEN = {  # importer package -> packages it must not import
    "plant_sim": ("autopilot",),
    "autopilot": ("plant_sim",),
    "hfa_bus": ("plant_sim", "autopilot"),
    "gcs_tools": ("plant_sim", "autopilot", "hfa_bus"),
}
ENDPOINT = "autopilot.mavlink.endpoint"
ENDPOINT_BUILDERS = {"autopilot.mavlink", "autopilot.mavlink.server", "autopilot.mavlink.demo"}


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph(*PACKAGES, include_external_packages=False, cache_dir=None)


def _edges(graph) -> dict[str, set[str]]:
    return {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}


def strongly_connected_components(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative (no recursion limit on deep import chains)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            for nxt in successors:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(edges.get(nxt, ())))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        component.append(m)
                        if m == node:
                            break
                    components.append(sorted(component))
    return components


def _cycle_text(graph, component: list[str]) -> str:
    """One concrete cycle through the component: a -> b, then b's shortest way back to a."""
    members = set(component)
    a = component[0]
    b = sorted(set(graph.find_modules_directly_imported_by(a)) & members)[0]
    back = graph.find_shortest_chain(importer=b, imported=a) or (b, a)
    return " -> ".join((a, *back))


def test_the_strongly_connected_components_of_a_known_graph():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e"}}
    assert sorted(strongly_connected_components(edges)) == [["a", "b", "c"], ["d"], ["e"]]


def test_no_import_cycle_between_modules(graph):
    edges = _edges(graph)
    cycles = [c for c in strongly_connected_components(edges)
              if len(c) > 1 or c[0] in edges[c[0]]]
    assert not cycles, "import cycles:\n" + "\n".join(
        f"  {_cycle_text(graph, c)}   (component: {', '.join(c)})" for c in cycles)


def _package(module: str) -> str:
    return module.split(".", 1)[0]


@pytest.mark.parametrize("importer", sorted(FORBIDDEN))
def test_layering(graph, importer):
    bad = []
    for m in sorted(graph.find_descendants(importer) | {importer}):
        for imported in sorted(graph.find_modules_directly_imported_by(m)):
            if _package(imported) in FORBIDDEN[importer]:
                lines = [d["line_number"] for d in graph.get_import_details(
                    importer=m, imported=imported)]
                bad.append(f"{m} imports {imported} (line {', '.join(map(str, lines))})")
    assert not bad, f"{importer} must not import {', '.join(FORBIDDEN[importer])}:\n" \
        + "\n".join(bad)


def test_only_the_endpoint_builders_import_the_endpoint(graph):
    importers = set(graph.find_modules_that_directly_import(ENDPOINT))
    assert importers <= ENDPOINT_BUILDERS, sorted(importers - ENDPOINT_BUILDERS)
