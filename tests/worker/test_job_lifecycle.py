"""A job row always ends with a status and a reason (run in-process on the real database)."""

from __future__ import annotations

import pytest

from backend.db.tables import Job
from worker.job_lifecycle import JobContext, run_job


@pytest.fixture
def job(db_session) -> Job:
    row = Job(kind="test", status="queued", parameters={})
    db_session.add(row)
    db_session.commit()
    return row


def reload(db_session, job: Job) -> Job:
    db_session.expire_all()
    return db_session.get(Job, job.id)


def test_success_records_progress_heartbeat_and_provenance(db_session, job) -> None:
    seen = []

    def body(ctx: JobContext) -> None:
        ctx.progress(0.5, "half way")
        seen.append((ctx.job.status, ctx.job.progress))

    run_job(job.id, body)
    done = reload(db_session, job)
    assert seen == [("running", 0.5)]
    assert done.status == "succeeded" and done.progress == 1.0
    assert done.started_at and done.finished_at and done.heartbeat_at
    assert done.deliveries == 1 and done.provenance["numpy"]
    assert done.error is None


def test_failure_stores_the_exception_and_traceback_summary(db_session, job) -> None:
    def body(ctx: JobContext) -> None:
        ctx.progress(0.3, "working")
        raise ValueError("the data had no usable points")

    run_job(job.id, body)
    failed = reload(db_session, job)
    assert failed.status == "failed"
    assert failed.error.startswith("ValueError: the data had no usable points")
    assert "Traceback" in failed.error
    assert failed.progress == pytest.approx(0.3) and failed.progress_message == "working"


def test_cancel_requested_while_running_stops_at_next_progress(db_session, job) -> None:
    from backend.db.session import session_factory

    def body(ctx: JobContext) -> None:
        with session_factory()() as other:  # the API, in another session
            other.get(Job, job.id).cancel_requested = True
            other.commit()
        ctx.progress(0.6, "never recorded")
        raise AssertionError("progress() should have raised JobCancelled")

    run_job(job.id, body)
    cancelled = reload(db_session, job)
    assert cancelled.status == "cancelled" and cancelled.error is None


def test_redelivery_cap_marks_failed_with_reason(db_session, job, settings) -> None:
    job.deliveries = settings.job_max_deliveries
    job.status = "running"  # its worker died mid-run; this is one delivery too many
    job.progress, job.progress_message = 0.4, "fitting"
    db_session.commit()
    ran = []
    run_job(job.id, lambda ctx: ran.append(1))
    failed = reload(db_session, job)
    assert ran == []
    assert failed.status == "failed"
    assert f"limit {settings.job_max_deliveries}" in failed.error and "fitting" in failed.error


def test_final_jobs_are_not_rerun(db_session, job) -> None:
    job.status = "succeeded"
    db_session.commit()
    run_job(job.id, lambda ctx: pytest.fail("must not run"))
    assert reload(db_session, job).deliveries == 0
