"""``dump contacts``: the force network as lines between particle centres (``.vtp``)."""

from __future__ import annotations

from deckrun.driver.dumps.registry import DumpStyle, register


@register
class ContactsDump(DumpStyle):
    """One line per load-bearing particle pair of the last step, centroid to
    centroid (to the contact point for a wall), with cell data
    ``normal_force``, ``tangential_force`` (N/m), ``status``, ``strong``
    (normal force at least the mean), ``first``, ``second``
    (``observe.contact_lines``)."""

    name = "contacts"
    suffix = ".vtp"
    doc = ("the force network: one line per load-bearing pair, centroid to centroid (to the "
           "contact point for a wall), with cell data ``normal_force``, ``tangential_force``, "
           "``status``, ``strong``, ``first`` and ``second``")

    def write(self, path, engine, ref, context) -> None:
        from deckrun.io.vtk_output import write_contacts_vtp
        from deckrun.driver import observe

        cl = observe.contact_lines(engine)
        write_contacts_vtp(path, cl.centres_a, cl.centres_b, cell_data=cl.cell_data,
                           time=engine.time)
