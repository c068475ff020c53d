"""Exit statuses of the ``conegrasp`` command, and the ``--exit-code`` status of a result
(see :mod:`conegrasp.cli`)."""

from __future__ import annotations

EXIT_FORCE_CLOSURE = 0
EXIT_NOT_FORCE_CLOSURE = 1
EXIT_INPUT = 2
EXIT_INTERNAL = 3
EXIT_UNDECIDED = 4


def verdict_code(command: str, d: dict) -> int:
    """The ``--exit-code`` status of one result (see the module docstring).

    ``curve``: each entry of ``per_kappa`` is read as a ``tolerance`` result;
    one verified failure at ρ = 0 (1) decides the curve, since it refutes the
    claim "force-closure at every κ of the curve"; otherwise an undecided κ
    (4) leaves the curve undecided; 0 only when ρ^S > 0 at every κ.
    """
    if command == "curve":
        codes = {verdict_code("tolerance", r) for r in d["per_kappa"]}
        for c in (EXIT_NOT_FORCE_CLOSURE, EXIT_UNDECIDED):
            if c in codes:
                return c
        return EXIT_FORCE_CLOSURE if codes else EXIT_UNDECIDED
    if command == "tolerance":
        if d.get("method") == "global":
            lo, hi = d.get("rho_s_lower") or 0.0, d.get("rho_s_upper_certified")
            return (EXIT_FORCE_CLOSURE if lo > 0 else EXIT_NOT_FORCE_CLOSURE if hi == 0
                    else EXIT_UNDECIDED)
        if d["rho_s"] > 0:
            return EXIT_FORCE_CLOSURE
        if str(d.get("status", "")).startswith("not force-closure"):
            return EXIT_NOT_FORCE_CLOSURE
        return EXIT_UNDECIDED
    fc = d.get("force_closure")
    return {True: EXIT_FORCE_CLOSURE, False: EXIT_NOT_FORCE_CLOSURE}.get(fc, EXIT_UNDECIDED)


#: precedence of exit statuses when several SPECs ran: the first present wins
WORST = (EXIT_INTERNAL, EXIT_INPUT, EXIT_UNDECIDED, EXIT_NOT_FORCE_CLOSURE, EXIT_FORCE_CLOSURE)
