"""ROS domain ids that no other process on this machine is using (no rclpy).

A domain id is claimed with an advisory lock on a file in the temporary directory; the lock is
released when the holder releases it or dies, so concurrent studies and test runs on one machine
never share a DDS domain.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_DIR = Path(tempfile.gettempdir()) / "uarm_control_ros_domains"
#: Valid Fast DDS domain ids with room for its port arithmetic.
DOMAINS = range(1, 200)
#: Claims made by this process so far: each claim starts its search one domain further, so
#: consecutive runs of one process (one test after another) never reuse the domain just released
#: while DDS state of its killed participants may linger (a Fast DDS lease lasts 20 s).
_claims = 0


def _make_private(fd: int) -> None:
    """Mode 0600 on a lock file this user owns (one made before this rule may be 0666)."""
    if os.fstat(fd).st_uid == os.getuid():
        os.fchmod(fd, 0o600)


def claim_domain() -> tuple[int, int]:
    """Claim a free domain id; returns ``(domain_id, lock_fd)`` — pass the fd to :func:`release_domain`."""
    LOCK_DIR.mkdir(mode=0o700, exist_ok=True)
    if LOCK_DIR.stat().st_uid == os.getuid():
        LOCK_DIR.chmod(0o700)
    global _claims
    start = (os.getpid() + _claims) % len(DOMAINS)
    _claims += 1
    for offset in range(len(DOMAINS)):
        domain = DOMAINS[(start + offset) % len(DOMAINS)]
        fd = os.open(LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o600)
        _make_private(fd)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return domain, fd
    raise RuntimeError(f"no free ROS domain id in {DOMAINS.start}..{DOMAINS.stop - 1}")


def release_domain(fd: int) -> None:
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)


@contextmanager
def private_domain() -> Iterator[int]:
    """``with private_domain() as domain_id:`` — a domain id nobody else uses meanwhile."""
    domain, fd = claim_domain()
    try:
        yield domain
    finally:
        release_domain(fd)
