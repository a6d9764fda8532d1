"""The workspace installs every declared executable the ROS way.

Checked on the bootstrap's own build (``install/``, a symlink install that `make test`
and CI build before the tests: from scratch on a fresh clone), and, opt-in
(``pytest -m slow``, 45 s), on a second from-scratch build without ``--symlink-install``
into a scratch folder, the way a user copying the workspace would build it.
"""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import REPO

PYTHON_PACKAGES = ('pneu_twin', 'pneu_control')


def declared_console_scripts(setup_py: Path) -> list[str]:
    """Executable names in ``entry_points['console_scripts']`` of a setup.py, read statically."""
    tree = ast.parse(setup_py.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    entries = ast.literal_eval(value)
                    return [entry.split('=')[0].strip() for entry in entries]
    raise AssertionError(f'{setup_py}: no console_scripts entry point list')


def test_declared_scripts_parser_reads_entries(tmp_path):
    # the check below is only as good as this parser: make sure it sees entries
    setup_py = tmp_path / 'setup.py'
    setup_py.write_text("setup(entry_points={'console_scripts': ['plant = a.b:main', 'x=y:z']})")
    assert declared_console_scripts(setup_py) == ['plant', 'x']


def bootstrap_install() -> Path:
    """The workspace's own install base (scripts/bootstrap.sh builds it)."""
    install = REPO / 'install'
    assert (install / 'setup.bash').is_file(), 'no install/: run scripts/bootstrap.sh'
    return install


@pytest.fixture(scope='module')
def fresh_install(tmp_path_factory) -> Path:
    """Build the whole workspace into a scratch build/install base, as a user would."""
    base = tmp_path_factory.mktemp('colcon')
    cmd = ['colcon', '--log-base', str(base / 'log'), 'build',
           '--base-paths', str(REPO),
           '--build-base', str(base / 'build'), '--install-base', str(base / 'install'),
           '--cmake-args', '-DBUILD_TESTING=OFF', f'-DPython3_EXECUTABLE={sys.executable}']
    done = subprocess.run(cmd, cwd=base, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    return base / 'install'


def assert_executables_installed(install_base: Path, package: str) -> None:
    install = install_base / package
    assert (install / 'share' / package / 'package.xml').is_file()
    marker = install / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    assert marker.is_file(), 'ament index marker missing: ros2 run would not find the package'
    for exe in declared_console_scripts(REPO / package / 'setup.py'):
        path = install / 'lib' / package / exe
        assert path.is_file() and os.access(path, os.X_OK), f'{package}: {exe} not at {path}'


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_every_declared_executable_is_installed(package):
    assert_executables_installed(bootstrap_install(), package)


@pytest.mark.slow
@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_every_declared_executable_is_installed_by_a_copy_build(fresh_install, package):
    assert_executables_installed(fresh_install, package)


def messages_import(install_base: Path) -> None:
    """The messages import (and serialize) from ``install_base``'s pneu_interfaces."""
    env = os.environ.copy()
    site = install_base / 'pneu_interfaces' / 'lib' / 'python3.11' / 'site-packages'
    env['PYTHONPATH'] = f"{site}{os.pathsep}{env.get('PYTHONPATH', '')}"
    env['LD_LIBRARY_PATH'] = f"{install_base / 'pneu_interfaces' / 'lib'}{os.pathsep}{env.get('LD_LIBRARY_PATH', '')}"
    code = ('import pneu_interfaces.msg as m, sys; '
            'print(m.__file__); '
            'from rclpy.serialization import serialize_message as s; '
            '[s(t()) for t in (m.Setpoint, m.CylinderState, m.ValveCommand)]')
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(str(site))


def test_messages_import_from_the_install():
    messages_import(bootstrap_install())


@pytest.mark.slow
def test_messages_import_from_a_copy_build(fresh_install):
    messages_import(fresh_install)


def test_demo_writes_outside_the_tracked_tree():
    """`make demo` must leave the checkout clean: its default output is ignored by git."""
    from pneu_twin.commands.demo import DEFAULT_OUT
    for name in ('demo-step.mcap', 'demo-step.json', 'demo-step.png'):
        path = DEFAULT_OUT / name
        done = subprocess.run(['git', 'check-ignore', '-q', str(path)], cwd=REPO)
        assert done.returncode == 0, f'{path} would be tracked by git'
