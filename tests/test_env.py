"""scripts/env.sh: one ROS domain per checkout, the same in every shell; yours wins."""
import os
import pathlib
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _checkout(base):
    """A stand-in checkout: scripts/env.sh and a .venv/bin/python, nothing built."""
    (base / 'scripts').mkdir(parents=True)
    shutil.copy(ROOT / 'scripts' / 'env.sh', base / 'scripts' / 'env.sh')
    (base / '.venv' / 'bin').mkdir(parents=True)
    os.symlink(sys.executable, base / '.venv' / 'bin' / 'python')
    return base


def _domain(*checkouts, env=None):
    """ROS_DOMAIN_ID after sourcing each checkout's env.sh in turn, in one fresh bash."""
    script = ''.join(f'source {c}/scripts/env.sh >/dev/null 2>&1; ' for c in checkouts)
    base = {k: v for k, v in os.environ.items()
            if k not in ('ROS_DOMAIN_ID', 'TRT_CHECKOUT_DOMAIN_ID')}
    out = subprocess.run(['bash', '-c', script + 'echo "$ROS_DOMAIN_ID"'], capture_output=True,
                         text=True, env=dict(base, TRT_ENV_NO_WORKSPACE='1', **(env or {})),
                         timeout=60, check=True)
    return out.stdout.strip()


def test_one_domain_per_checkout_in_every_shell(tmp_path):
    a, b = _checkout(tmp_path / 'a'), _checkout(tmp_path / 'b')
    first = _domain(a)
    assert first.isdigit() and 1 <= int(first) <= 99        # (the tests use 100..232)
    assert _domain(a) == first                               # another shell: the same
    assert _domain(a, a) == first                            # sourced twice: the same
    assert _domain(a, b) == _domain(b)                       # then another checkout: its own
    cksum = subprocess.run(['cksum'], input=str(a), capture_output=True, text=True,
                           check=True).stdout.split()[0]
    assert int(first) == int(cksum) % 99 + 1                 # from the checkout's path


def test_an_exported_domain_wins(tmp_path):
    a, b = _checkout(tmp_path / 'a'), _checkout(tmp_path / 'b')
    assert _domain(a, env={'ROS_DOMAIN_ID': '42'}) == '42'
    assert _domain(a, b, env={'ROS_DOMAIN_ID': '42'}) == '42'
