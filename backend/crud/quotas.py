"""Per-user limits on queued and running work, so one user cannot fill the queue for the lab.

Three limits, each the installation's default (settings) unless an admin set another for
the user: pore-scale runs queued or running, their estimated CPU-hours, and other jobs
(fits, comparisons, joint fits) queued or running. A submission that would pass a limit is
refused whole (a sweep counts all its points) with :class:`QuotaExceeded`, a 429 naming the
figures. The user's row is locked while the check and the insert run (PostgreSQL), so two
submissions at once cannot both slip under the limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.db.tables import Job, JobStatus, Simulation, User
from backend.settings import Settings

ACTIVE = (JobStatus.queued.value, JobStatus.running.value)


class QuotaExceeded(Exception):
    """A submission over one of the user's limits (answered 429)."""

    def __init__(self, message: str, *, limit_name: str, limit: float, active: float,
                 requested: float) -> None:
        super().__init__(message)
        self.limit_name, self.limit, self.active, self.requested = (
            limit_name, limit, active, requested)

    def detail(self) -> dict[str, Any]:
        return {"message": str(self), "limit_name": self.limit_name, "limit": self.limit,
                "active": self.active, "requested": self.requested}


@dataclass(frozen=True)
class Limits:
    runs: int
    run_hours: float
    jobs: int


def limits_for(user: User, settings: Settings) -> Limits:
    """The user's limits: an admin's setting for this user, else the installation's."""
    return Limits(
        runs=user.max_active_runs if user.max_active_runs is not None
        else settings.user_max_active_runs,
        run_hours=user.max_active_run_hours if user.max_active_run_hours is not None
        else settings.user_max_active_run_hours,
        jobs=user.max_active_jobs if user.max_active_jobs is not None
        else settings.user_max_active_jobs)


def _locked_user(session: Session, user_id: int) -> User | None:
    return session.scalars(select(User).where(User.id == user_id).with_for_update()).first()


def run_hours(estimate: dict[str, Any], settings: Settings) -> float:
    """Estimated CPU-hours of a run from its stored estimate (wall time x threads)."""
    return float(estimate.get("expected_minutes") or 0.0) / 60.0 * settings.sph_threads


def check_runs(session: Session, settings: Settings, user_id: int | None,
               new_hours: list[float]) -> None:
    """Refuse ``len(new_hours)`` more runs of these CPU-hours if they pass a limit."""
    user = _locked_user(session, user_id) if user_id is not None else None
    if user is None:
        return
    limits = limits_for(user, settings)
    estimates = session.scalars(
        select(Simulation.estimate).join(Job, Job.id == Simulation.job_id)
        .where(Job.owner_id == user.id, Job.status.in_(ACTIVE))).all()
    active_runs, active_hours = len(estimates), sum(run_hours(e, settings) for e in estimates)
    wanted, hours = len(new_hours), sum(new_hours)
    if active_runs + wanted > limits.runs:
        raise QuotaExceeded(
            f"you have {active_runs} pore-scale runs queued or running; {wanted} more would "
            f"pass your limit of {limits.runs} (wait for some to finish, cancel some, or ask "
            "an admin to raise the limit)", limit_name="max_active_runs", limit=limits.runs,
            active=active_runs, requested=wanted)
    if active_hours + hours > limits.run_hours:
        raise QuotaExceeded(
            f"your queued and running pore-scale runs are estimated at {active_hours:.3g} "
            f"CPU-hours; this submission ({hours:.3g} h) would pass your limit of "
            f"{limits.run_hours:g} CPU-hours (wait for runs to finish, cancel some, or ask an "
            "admin to raise the limit)", limit_name="max_active_run_hours",
            limit=limits.run_hours, active=float(f"{active_hours:.6g}"),
            requested=float(f"{hours:.6g}"))


def check_jobs(session: Session, settings: Settings, user_id: int | None, wanted: int = 1) -> None:
    """Refuse ``wanted`` more fit-type jobs (fits, comparisons, joint fits) past the limit."""
    user = _locked_user(session, user_id) if user_id is not None else None
    if user is None:
        return
    limit = limits_for(user, settings).jobs
    active = session.scalar(select(func.count()).select_from(Job).where(
        Job.owner_id == user.id, Job.status.in_(ACTIVE), Job.kind != "simulation")) or 0
    if active + wanted > limit:
        raise QuotaExceeded(
            f"you have {active} fit jobs queued or running; {wanted} more would pass your "
            f"limit of {limit} (wait for some to finish, cancel some, or ask an admin to "
            "raise the limit)", limit_name="max_active_jobs", limit=limit, active=active,
            requested=wanted)
