"""What `quadcosim campaign run` prints when it ends."""

from __future__ import annotations

from quadcosim.scenarios.campaign.runner import CampaignOutcome


def format_outcome(outcome: CampaignOutcome) -> str:
    """Flights flown (by status), not flown and skipped, wall time, why flights were not
    flown, the files written."""
    statuses = ", ".join(f"{n} {status}" for status, n in sorted(outcome.statuses.items()))
    rate = outcome.flown / outcome.wall_s if outcome.wall_s > 0.0 else 0.0
    lines = [
        f"campaign {outcome.folder}: {outcome.samples} samples, {outcome.flown} flights flown "
        f"({statuses or 'none'}), {outcome.flights_not_flown} not flown, {outcome.skipped} "
        f"already stored; {outcome.wall_s:.1f} s ({rate:.1f} flights/s)"
    ]
    lines += [f"not flown: {n}, {why}" for why, n in sorted(outcome.not_flown.items())]
    if outcome.dashboard:
        lines.append(f"Dask dashboard: {outcome.dashboard}")
    lines += [f"wrote {path}" for path in outcome.files]
    return "\n".join(lines)
