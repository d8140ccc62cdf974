"""Normalised solver statistics: the same fields whatever CasADi plugin ran."""

from dataclasses import asdict, dataclass
import math

# Return statuses that mean the solver reached a point it considers a solution.
_CONVERGED_STATUSES = {
    'Solve_Succeeded', 'Solved_To_Acceptable_Level', 'SUCCESS', 'Solve_Success',
    'solved', 'SOLVED', 'Optimal', 'optimal', 'Succeeded',
}


@dataclass(frozen=True)
class SolverStats:
    """What one solve did, in the units the JSON output and the benchmarks use."""

    solver: str            # CasADi plugin name: 'ipopt', 'fatrop', 'bonmin', ...
    converged: bool        # the solver reports success (not yet the independent check)
    status: str            # the solver's own return status text
    iterations: int        # solver iterations (IPOPT: iter_count)
    solve_time_s: float    # wall time of the solve call, seconds
    cost: float            # objective value at the returned point

    def to_dict(self) -> dict:
        """The fields as a plain dict (the JSON form)."""
        return asdict(self)


def stats_from_casadi(solver_name: str, casadi_stats: dict, cost: float,
                      wall_time_s: float) -> 'SolverStats':
    """Build ``SolverStats`` from ``casadi.Function.stats()`` of an nlpsol or qpsol."""
    status = str(casadi_stats.get('return_status', casadi_stats.get('status', 'unknown')))
    converged = bool(casadi_stats.get('success', False)) or status in _CONVERGED_STATUSES
    iterations = casadi_stats.get('iter_count')
    if iterations is None:
        iterations = casadi_stats.get('iterations', {}).get('iter', [-1])
        iterations = iterations[-1] if isinstance(iterations, list) and iterations else -1
    cost = float(cost)
    if not math.isfinite(cost):
        converged = False
    return SolverStats(
        solver=solver_name,
        converged=converged,
        status=status,
        iterations=int(iterations),
        solve_time_s=float(wall_time_s),
        cost=cost,
    )


def readable_status(casadi_stats: dict) -> dict:
    """The stats with an integer return code (fatrop) named by CasADi's unified status."""
    casadi_stats = dict(casadi_stats)
    code = casadi_stats.get('return_status')
    if not isinstance(code, str):
        unified = casadi_stats.get('unified_return_status', 'unknown')
        casadi_stats['return_status'] = f'{unified} (code {code})'
    return casadi_stats
