"""Callback SSRF, forged Host headers and leaked server paths, on a live server and a real store."""

from __future__ import annotations

import threading
import time
from http.server import BaseHTTPRequestHandler, HTTPServer
from typing import ClassVar

import pytest
from conftest import KEYS
from servicekit import submit, wait_job

from delineate.app.jobs.callbacks import deliver_due
from delineate.app.jobs.urlguard import CallbackRefused, check_callback_url

ALPHA, _ = KEYS


class _Listener(BaseHTTPRequestHandler):
    """Records every request; answers 307 to /elsewhere on /redirect, else 204."""

    calls: ClassVar[list[tuple[str, str]]] = []

    def do_POST(self):
        self.rfile.read(int(self.headers.get("Content-Length", 0)))
        type(self).calls.append((self.path, self.headers.get("Host", "")))
        if self.path == "/redirect":
            self.send_response(307)
            self.send_header("Location", "/elsewhere")
        else:
            self.send_response(204)
        self.end_headers()

    do_GET = do_POST

    def log_message(self, *args):
        pass


@pytest.fixture
def listener():
    _Listener.calls = []
    srv = HTTPServer(("127.0.0.1", 0), _Listener)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield srv.server_port
    srv.shutdown()
    srv.server_close()


def _targets(port: int, own: int) -> list[tuple[str, str]]:
    return [
        (f"http://127.0.0.1:{port}/hook", "loopback"),
        (f"http://localhost:{port}/hook", "loopback"),
        (f"http://2130706433:{port}/hook", "loopback"),  # decimal 127.0.0.1
        (f"http://0177.0.0.1:{port}/hook", "loopback"),  # octal
        (f"http://0x7f.1:{port}/hook", "loopback"),  # hex, short form
        (f"http://[::1]:{port}/hook", "loopback"),
        (f"http://[::ffff:127.0.0.1]:{port}/hook", "loopback"),  # IPv4-mapped
        ("http://127.0.0.1:22/", "loopback"),
        (f"http://127.0.0.1:{own}/processes", "this service itself"),
        ("http://169.254.169.254/latest/meta-data/", "link-local"),
        ("http://[fe80::1]/", "link-local"),
        ("http://10.0.0.7/", "private"),
        ("http://192.168.1.1/", "private"),
        ("http://100.64.0.1/", "private"),
        ("http://[fd00::1]/", "private"),
        ("http://224.0.0.1/", "multicast"),
        ("http://0.0.0.0:8000/", "unspecified"),
        ("http://[::]/", "unspecified"),
    ]


def test_callbacks_to_internal_targets_are_refused_with_the_reason(server, small, listener):
    with server.client(ALPHA) as c:
        before = len(c.get("/jobs", params={"limit": 1000}).json()["jobs"])
        for url, reason in _targets(listener, server.port):
            for field in ("successUri", "failedUri", "inProgressUri"):
                r = submit(c, {"image": {"href": str(small / "image.tif")}}, subscriber={field: url})
                assert r.status_code == 422, (url, r.text)
                assert r.headers["content-type"].startswith("application/problem+json")
                detail = r.json()["detail"]
                assert detail.startswith(f"subscriber.{field}:") and reason in detail, (url, detail)
                assert "Traceback" not in r.text
        # nothing was created, and nothing reached the listener
        assert len(c.get("/jobs", params={"limit": 1000}).json()["jobs"]) == before
    time.sleep(0.5)
    assert _Listener.calls == []


def test_an_unresolvable_callback_host_is_refused(server, small):
    with server.client(ALPHA) as c:
        r = submit(c, {"image": {"href": str(small / "image.tif")}},
                   subscriber={"successUri": "http://no-such-host.invalid/hook"})
    assert r.status_code == 422 and "does not resolve" in r.json()["detail"]


def test_an_allowed_private_host_gets_its_callback_but_never_the_service_itself(make_server, small, listener):
    srv = make_server(keys=KEYS, workers=1, env={"DELINEATE_CALLBACK_ALLOW_HOSTS": "127.0.0.1"}).start()
    with srv.client(ALPHA) as c:
        own = submit(c, {"image": {"href": str(small / "image.tif")}},
                     subscriber={"successUri": f"http://127.0.0.1:{srv.port}/jobs"})
        assert own.status_code == 422 and "this service itself" in own.json()["detail"]
        r = submit(c, {"image": {"href": str(small / "image.tif")}},
                   subscriber={"successUri": f"http://127.0.0.1:{listener}/done"})
        assert r.status_code == 201, r.text
        wait_job(c, r.json()["jobID"])
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and not _Listener.calls:
        time.sleep(0.1)
    assert _Listener.calls == [("/done", f"127.0.0.1:{listener}")]


def _job_with_callback(store, url):
    job, _ = store.create(process="road-extraction", owner="o", inputs={"image": "/x.tif"},
                          options={"base_url": "http://h"}, max_attempts=1, timeout_s=60, max_queue=10,
                          idempotency_key=None, request_hash="h")
    store.add_callbacks(job.id, [(url, {"jobID": job.id})])
    return job


def test_the_sender_checks_again_and_gives_up_on_a_refused_target(store, listener):
    # a URL that passed at submission but is internal when sent (e.g. its DNS answer changed)
    job = _job_with_callback(store, f"http://127.0.0.1:{listener}/hook")
    assert deliver_due(store, attempts=5, backoff_s=0.01) == 0
    (row,) = store.callbacks_of(job.id)
    assert row["state"] == "failed" and row["last_error"].startswith("refused:") and row["attempts"] == 1
    time.sleep(0.2)
    assert _Listener.calls == []


def test_the_sender_follows_no_redirect(store, listener):
    job = _job_with_callback(store, f"http://127.0.0.1:{listener}/redirect")
    assert deliver_due(store, attempts=5, backoff_s=0.01, allow_hosts=["127.0.0.0/8"]) == 0
    (row,) = store.callbacks_of(job.id)
    assert row["state"] == "pending" and row["last_error"] == "HTTP 307"
    assert [p for p, _ in _Listener.calls] == ["/redirect"]


def test_the_sender_posts_to_the_checked_address_with_the_urls_host(store, listener):
    # the name is resolved and checked when sent, and the POST goes to that address (a later
    # DNS answer cannot redirect it), with the URL's own name in Host
    url = f"http://localhost:{listener}/hook"
    target = check_callback_url(url, allow_hosts=["localhost"])
    assert target.address in ("127.0.0.1", "::1") and target.host_header == f"localhost:{listener}"
    assert "localhost" not in target.url
    with pytest.raises(CallbackRefused, match=r"localhost resolves to .*loopback"):
        check_callback_url(url)
    job = _job_with_callback(store, url)
    assert deliver_due(store, attempts=5, backoff_s=0.01) == 0
    assert store.callbacks_of(job.id)[0]["state"] == "failed"
    assert _Listener.calls == []
    job = _job_with_callback(store, url)
    assert deliver_due(store, attempts=5, backoff_s=0.01, allow_hosts=["localhost"]) == 1
    assert _Listener.calls == [("/hook", f"localhost:{listener}")]


def test_a_forged_host_header_is_refused_and_a_public_url_is_used(server, make_server, small):
    with server.client(ALPHA) as c:
        r = c.get("/processes", headers={"Host": "evil.example"})
        assert r.status_code == 400 and r.headers["content-type"].startswith("application/problem+json")
        assert "DELINEATE_PUBLIC_URL" in r.json()["detail"]
        r = submit(c, {"image": {"href": str(small / "image.tif")}}, headers={"Host": "evil.example"})
        assert r.status_code == 400 and "Location" not in r.headers
    srv = make_server(keys=KEYS, workers=0,
                      env={"DELINEATE_PUBLIC_URL": "https://roads.example.org/api/"}).start()
    with srv.client(ALPHA) as c:
        r = submit(c, {"image": {"href": str(small / "image.tif")}}, headers={"Host": "evil.example"})
        assert r.status_code == 201
        assert r.headers["Location"].startswith("https://roads.example.org/api/jobs/")
        assert all(link["href"].startswith("https://roads.example.org/api/") for link in r.json()["links"])
