"""The job store's contract, on SQLite and on a real PostgreSQL server."""

from __future__ import annotations

import os
import threading
import time

import pytest

from delineate.app.errors import ConflictError, QueueFullError
from delineate.app.jobs.store import Upload


def new(store, owner="o", key=None, digest="h", max_queue=100, attempts=2, timeout=60.0):
    return store.create(
        process="road-extraction",
        owner=owner,
        inputs={"image": "/x.tif"},
        options={"base_url": "http://h"},
        max_attempts=attempts,
        timeout_s=timeout,
        max_queue=max_queue,
        idempotency_key=key,
        request_hash=digest,
    )


def test_a_job_goes_from_accepted_to_successful(store):
    job, created = new(store)
    assert created and job.status == "accepted" and job.attempts == 0
    claimed = store.claim("w1", lease_s=30)
    assert claimed.id == job.id and claimed.status == "running" and claimed.attempts == 1
    assert store.claim("w2", lease_s=30) is None
    assert store.mark_started(job.id, "w1", host="h", pid=os.getpid())
    assert not store.mark_started(job.id, "w1", host="h", pid=os.getpid())  # once only
    assert store.heartbeat(
        job.id,
        "w1",
        lease_s=30,
        progress=40,
        message="LD tiles: 2 of 5",
        stages=[{"stage": "LD tiles", "progress": 40, "message": ""}],
    )
    assert not store.heartbeat(job.id, "w2", lease_s=30)  # not w2's lease
    got = store.get(job.id)
    assert (got.progress, got.message, got.stages[0]["stage"]) == (40, "LD tiles: 2 of 5", "LD tiles")
    assert store.finish(
        job.id,
        "w1",
        status="successful",
        message="done",
        results={"roads": {"file": "roads.geojson", "mediaType": "application/geo+json"}},
        callbacks=[("http://cb/done", {"jobID": job.id})],
    )
    done = store.get(job.id)
    assert done.status == "successful" and done.progress == 100 and done.lease_owner is None
    assert done.results["roads"]["file"] == "roads.geojson"
    assert [c.url for c in store.due_callbacks()] == ["http://cb/done"]
    assert store.due_callbacks() == []  # held while being delivered


def test_expired_lease_is_retried_then_failed(store):
    job, _ = new(store, attempts=2)
    store.claim("w1", lease_s=0.01)
    time.sleep(0.05)
    retried, failed = store.expire_leases()
    assert [j.id for j in retried] == [job.id] and failed == []
    assert store.get(job.id).status == "accepted"
    assert not store.heartbeat(job.id, "w1", lease_s=30)  # the old worker lost it
    store.claim("w2", lease_s=0.01)
    time.sleep(0.05)
    retried, failed = store.expire_leases()
    assert retried == [] and [j.id for j in failed] == [job.id]
    gone = store.get(job.id)
    assert gone.status == "failed" and "lease expired" in gone.message and gone.error_status == 500


def test_dead_worker_and_restart_recovery(store):
    a, _ = new(store, attempts=1)
    b, _ = new(store, attempts=2)
    store.claim("w1", lease_s=30)
    store.claim("w2", lease_s=30)
    store.mark_started(a.id, "w1", host="here", pid=2**22 + 7)  # no such process
    store.mark_started(b.id, "w2", host="here", pid=os.getpid())  # alive
    retried, failed = store.recover(host="here")
    assert ([j.id for j in retried], [j.id for j in failed]) == ([], [a.id])
    retried, failed = store.release_worker("w2", "its worker process died")
    assert [j.id for j in retried] == [b.id] and store.get(b.id).message.startswith("re-queued")


def test_requeue_does_not_count_the_attempt(store):
    job, _ = new(store, attempts=1)
    store.claim("w1", lease_s=30)
    assert store.requeue(job.id, "w1")
    assert store.get(job.id).attempts == 0 and store.get(job.id).status == "accepted"


def test_dismiss_and_timeouts(store):
    job, _ = new(store, timeout=-40.0)
    store.claim("w1", lease_s=30)
    assert store.dismiss(job.id).status == "dismissed"
    assert store.dismiss(job.id) is None
    assert not store.finish(job.id, "w1", status="successful", message="late")
    other, _ = new(store, timeout=-40.0)
    store.claim("w1", lease_s=30)
    _, failed = store.timed_out()
    assert [j.id for j in failed] == [other.id] and "run-time limit" in store.get(other.id).message


def test_idempotency_and_queue_limit(store):
    job, created = new(store, key="k1", digest="a")
    again, created_again = new(store, key="k1", digest="a")
    assert created and not created_again and again.id == job.id
    with pytest.raises(ConflictError):
        new(store, key="k1", digest="b")
    theirs, created = new(store, owner="someone-else", key="k1", digest="a")
    assert created and theirs.id != job.id
    with pytest.raises(QueueFullError):
        new(store, max_queue=2)
    assert store.count_active() == 2


def test_list_filters_pages_and_owners(store):
    ids = [new(store, owner="a" if i % 2 else "b")[0].id for i in range(5)]
    store.claim("w", lease_s=30)
    jobs, total = store.list_jobs(owner="b", limit=2)
    assert total == 3 and len(jobs) == 2
    assert {j.id for j in store.list_jobs(owner="b", limit=2, offset=2)[0]} <= set(ids)
    running, n = store.list_jobs(status=["running"])
    assert n == 1 and running[0].id == ids[0]
    assert store.list_jobs(process=["evaluation"])[1] == 0


def test_list_filters_by_creation_time_and_duration(store):
    first, _ = new(store, digest="1")
    time.sleep(0.05)
    second, _ = new(store, digest="2")
    by_time = {j.id for j in store.list_jobs(created=(second.created, None))[0]}
    assert by_time == {second.id}
    assert {j.id for j in store.list_jobs(created=(None, first.created))[0]} == {first.id}
    assert store.list_jobs(created=(first.created, second.created))[1] == 2
    # neither has started: no duration, so a duration bound leaves both out
    assert store.list_jobs(duration_s=(0, None))[1] == 0
    claimed = store.claim("w", lease_s=30)
    assert claimed is not None
    time.sleep(0.05)
    store.finish(claimed.id, "w", status="successful", message="done", results={}, callbacks=[])
    done, n = store.list_jobs(duration_s=(0, 60))
    assert n == 1 and done[0].id == claimed.id
    assert store.list_jobs(duration_s=(60, None))[1] == 0
    assert store.list_jobs(duration_s=(None, 0.01))[1] == 0  # it ran about 0.05 s


def test_callbacks_back_off_then_give_up(store):
    job, _ = new(store)
    store.add_callbacks(job.id, [("http://cb/x", {"a": 1})])
    (cb,) = store.due_callbacks()
    store.callback_result(cb.id, error="HTTP 503", retry_at=time.time() - 1)
    (cb,) = store.due_callbacks()
    assert cb.attempts == 1
    store.callback_result(cb.id, error="HTTP 503", retry_at=None)
    assert store.due_callbacks() == [] and store.callbacks_of(job.id)[0]["state"] == "failed"


def test_uploads(store):
    up = Upload("f" * 32, "o", "a.tif", "/d/uploads/x/a.tif", 10, time.time() - 100)
    store.add_upload(up)
    assert store.get_upload(up.id) == up
    assert store.old_uploads(time.time() - 50) == [up]
    assert store.delete_upload(up.id) == up and store.get_upload(up.id) is None


def test_concurrent_claims_take_each_job_once(store):
    ids = {new(store)[0].id for _ in range(30)}
    taken: list[str] = []
    lock = threading.Lock()

    def worker(name: str) -> None:
        while (job := store.claim(name, lease_s=30)) is not None:
            with lock:
                taken.append(job.id)

    threads = [threading.Thread(target=worker, args=(f"w{i}",)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(taken) == sorted(ids)


def add_version(store, job_id, owner, based_on, action="delete_edge", previous=None):
    return store.add_graph_version(
        job_id,
        owner,
        based_on=based_on,
        previous=based_on if previous is None else previous,
        action=action,
        detail={"edge_id": based_on},
        edges=10 - based_on,
        graph=f'{{"v": {based_on + 1}}}',
    )


def test_graph_versions_per_owner(store):
    job, _ = new(store, owner="a")
    assert store.graph_version(job.id, "a") is None and store.graph_versions(job.id, "a") == []
    first = add_version(store, job.id, "a", 0)
    second = add_version(store, job.id, "a", 1)
    assert (first.version, second.version, second.previous, second.detail) == (1, 2, 1, {"edge_id": 1})
    assert second.graph is None  # listings leave the graph out
    latest = store.graph_version(job.id, "a")
    assert (latest.version, latest.graph, latest.edges) == (2, '{"v": 2}', 9)
    assert store.graph_version(job.id, "a", 1).graph == '{"v": 1}'
    assert store.graph_version(job.id, "a", 3) is None
    assert [v.version for v in store.graph_versions(job.id, "a")] == [1, 2]
    # another owner's edits of the same job are a history of their own
    assert store.graph_version(job.id, "b") is None and store.graph_versions(job.id, "b") == []
    assert add_version(store, job.id, "b", 0).version == 1
    assert [v.version for v in store.graph_versions(job.id, "a")] == [1, 2]
    with pytest.raises(ConflictError, match="version 2, not 1"):
        add_version(store, job.id, "a", 1)  # stale: made from version 1
    assert store.delete_graph_versions(job.id) == 3
    assert store.graph_versions(job.id, "a") == [] and store.graph_versions(job.id, "b") == []


def test_concurrent_edits_of_one_version_store_one(store):
    job, _ = new(store)
    outcomes: list[str] = []
    lock = threading.Lock()

    def edit() -> None:
        try:
            add_version(store, job.id, "o", 0)
            result = "stored"
        except ConflictError:
            result = "conflict"
        with lock:
            outcomes.append(result)

    threads = [threading.Thread(target=edit) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(outcomes) == ["conflict"] * 5 + ["stored"]
    assert [v.version for v in store.graph_versions(job.id, "o")] == [1]


def test_finished_jobs_are_purged_after_the_retention(store):
    def finished(owner, status="successful", callback=False):
        job, _ = new(store, owner=owner, digest=owner)
        store.claim("w", lease_s=30)
        store.finish(job.id, "w", status=status, message="", results={},
                     callbacks=[("http://cb/x", {})] if callback else [])
        return job

    old, failed, waiting = finished("a"), finished("b", "failed"), finished("c", callback=True)
    add_version(store, old.id, "a", 0)
    running, _ = new(store, owner="d", digest="d")
    store.claim("w2", lease_s=30)
    time.sleep(0.01)
    cutoff = time.time()  # everything so far counts as old
    time.sleep(0.01)
    fresh = finished("e")
    assert store.purge_finished(cutoff - 3600) == []  # nothing ended an hour ago
    gone = store.purge_finished(cutoff)
    assert sorted(gone) == sorted([old.id, failed.id])  # the pending callback holds its job
    assert store.get(old.id) is None and store.get(failed.id) is None
    assert store.graph_versions(old.id, "a") == []
    assert store.get(waiting.id) is not None and store.get(running.id).status == "running"
    (cb,) = store.due_callbacks()
    store.callback_result(cb.id, error=None, retry_at=None)
    assert store.purge_finished(cutoff) == [waiting.id]
    assert store.get(fresh.id) is not None and store.purge_finished(time.time() + 1) == [fresh.id]
