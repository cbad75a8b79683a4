"""The per-machine domain lock (:func:`lfd_ros.domain.claim_domain`): held by one process at a
time, named in the refusal, freed by the kernel when its holder is killed."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from lfd_ros import domain

HOLD = """
import sys, time
from pathlib import Path
from lfd_ros import domain
domain.LOCK_DIR = Path(sys.argv[1])
nodes = ['lfd_monitor', 'recorder']
assert domain.claim_domain('lfd launch', nodes, domain=int(sys.argv[2])) is None
print('held', flush=True)
time.sleep(600)
"""


@pytest.fixture
def lock_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(domain, 'LOCK_DIR', tmp_path)
    return tmp_path


def hold(lock_dir: Path, number: int) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, '-c', HOLD, str(lock_dir), str(number)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == 'held'
    return proc


def test_one_holder_at_a_time_and_a_killed_holder_frees_the_domain(lock_dir: Path) -> None:
    holder = hold(lock_dir, 7)
    try:
        assert domain.claim_domain('lfd demo', ['x'], domain=7) == (
            f'lfd_monitor, recorder; lfd launch, pid {holder.pid}')
        assert domain.claim_domain('lfd demo', ['x'], domain=8) is None   # another domain
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(30)
    # the stale file (the dead holder's pid in it) does not block
    assert domain.claim_domain('lfd demo', ['x'], domain=7) is None
    assert f'"pid": {__import__("os").getpid()}' in domain.lock_path(7).read_text()
    assert domain.claim_domain('lfd demo', ['x'], domain=7) is None      # re-entrant
    domain.release_domain(7)
    domain.release_domain(8)
    again = hold(lock_dir, 7)                      # released: another process takes it
    again.send_signal(signal.SIGKILL)
    again.wait(30)


def test_check_domain_refuses_on_the_lock_and_allow_shared_starts(lock_dir: Path) -> None:
    """The refusal names the holder; it comes from the lock, whatever DDS discovery shows."""
    number = domain.domain_id()
    holder = hold(lock_dir, number)
    try:
        with pytest.raises(domain.SharedDomainError) as err:
            domain.check_domain(what='lfd demo', nodes=['sim_bridge'])
        text = str(err.value)
        assert text.startswith(f'another lfd graph runs on ROS_DOMAIN_ID={number} '
                               f'(lfd_monitor, recorder; lfd launch, pid {holder.pid}); '
                               'lfd demo would mix'), text
        assert number not in domain._claims
        assert domain.check_domain(allow_shared=True, window=0.2) == []
        assert number not in domain._claims        # shared: the lock stays the holder's
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(30)
