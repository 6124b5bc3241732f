"""Helpers shared by the machine tables: build a machine, find a transition, draw it."""
from __future__ import annotations

from transitions import Machine


def make_machine(model, states, transitions, initial, **kwargs) -> Machine:
    """A flat machine on ``model``: no Timeout threads, no queued callbacks, just the table."""
    return Machine(model=model, states=states, transitions=transitions, initial=initial,
                   auto_transitions=False, **kwargs)


def trigger_between(machine: Machine, source: str, dest: str) -> str | None:
    """The table's trigger that leads from ``source`` to ``dest``, if any."""
    for trigger, event in machine.events.items():
        for transition in event.transitions.get(source, []):
            if transition.dest == dest:
                return trigger
    return None


def mermaid(states, transitions, initial, title: str) -> str:
    """Draw a table as a mermaid state diagram (transitions' own mermaid engine)."""
    from transitions.extensions import GraphMachine

    class _Drawing:
        pass

    drawing = _Drawing()
    GraphMachine(model=drawing, states=states, transitions=transitions, initial=initial,
                 auto_transitions=False, graph_engine="mermaid", title=title)
    return drawing.get_graph().draw(None)
