"""The Dockerfile: lint it, and run its install steps and health check outside Docker.

No Docker engine runs on our machines, so the image's steps are checked the way they would
run: a fresh venv, ``pip install .`` of exactly the files the Dockerfile copies, its ``kdmr``
RUN steps with its environment, ``kdmr serve`` from another folder, then the HEALTHCHECK
command itself. The fresh venv sees this test run's own installed dependencies (a ``.pth``
line), so ``pip install .`` builds and installs the project from the copied files without
downloading and unpacking its dependencies again; installing those from scratch is what
``python3 dev.py test`` itself does on every fresh machine.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest
from conftest import free_port

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = (ROOT / "Dockerfile").read_text()


def test_dockerfile_lints_clean() -> None:
    hadolint = shutil.which("hadolint") or str(Path(sys.executable).with_name("hadolint"))
    done = subprocess.run([hadolint, "Dockerfile"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_dockerfile_runs_as_non_root_with_healthcheck_and_volume() -> None:
    final = DOCKERFILE.split("FROM ")[-1]
    assert re.search(r"^USER (?!root|0\b)\S+", final, re.M)
    assert "HEALTHCHECK" in final and "/healthz" in final
    assert re.search(r'^VOLUME \["/data"\]', final, re.M)
    assert '"--host", "0.0.0.0"' in final


def copied_paths() -> list[str]:
    """Sources of the build stage's COPY lines."""
    build = DOCKERFILE.split("FROM ")[1]
    out: list[str] = []
    for line in build.splitlines():
        if line.startswith("COPY "):
            out.extend(line.split()[1:-1])
    return out


def final_stage_env() -> dict[str, str]:
    """The ENV of the final stage (``KEY=value`` pairs, continued lines joined)."""
    final = DOCKERFILE.split("FROM ")[-1].replace("\\\n", " ")
    env: dict[str, str] = {}
    for line in final.splitlines():
        if line.startswith("ENV "):
            env.update(pair.split("=", 1) for pair in line[4:].split())
    return env


def final_stage_kdmr_runs() -> list[list[str]]:
    """The ``kdmr ...`` commands the final stage RUNs (each ``&&`` part)."""
    final = DOCKERFILE.split("FROM ")[-1].replace("\\\n", " ")
    out = []
    for line in final.splitlines():
        if line.startswith("RUN "):
            out += [part.split() for part in line[4:].split("&&") if part.split()[:1] == ["kdmr"]]
    return out


def healthcheck_argv() -> list[str]:
    """The HEALTHCHECK's exec-form command."""
    match = re.search(r"CMD (\[.*\])\s*$", DOCKERFILE.split("HEALTHCHECK")[1].split("\nCMD")[0],
                      re.M)
    assert match is not None
    return list(json.loads(match.group(1)))


@pytest.mark.server
def test_image_steps_install_and_pass_the_healthcheck(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    for name in copied_paths():
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(path, src / name)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    site = subprocess.run([str(venv / "bin" / "python"), "-c",
                           "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (Path(site) / "kdmr_test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"])
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet"]
    subprocess.run([*pip, "."], cwd=src, check=True)
    # the project itself came from the copied files, not from this checkout
    where = subprocess.run([str(venv / "bin" / "python"), "-c",
                            "import kdmr_core, server, web; print(kdmr_core.__file__)"],
                           cwd=tmp_path, capture_output=True, text=True, check=True).stdout
    assert where.startswith(site), where
    # the final stage's environment, with its paths moved under tmp_path
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    docker_env = final_stage_env()
    assert "NUMBA_CACHE_DIR" in docker_env and docker_env["OPENBLAS_NUM_THREADS"] == "1"
    runs = final_stage_kdmr_runs()
    assert runs == [["kdmr", "warm-up"]]
    for argv in runs:
        subprocess.run([str(venv / "bin" / argv[0]), *argv[1:]], cwd=tmp_path, env=env,
                       check=True)
    assert any(p.suffix == ".nbi" for p in (tmp_path / "numba-cache").rglob("*"))
    port = free_port()
    data = tmp_path / "data"
    server = subprocess.Popen(
        [str(venv / "bin" / "kdmr"), "serve", "--host", "127.0.0.1", "--port", str(port),
         "--data-dir", str(data), "--log-level", "warning"], cwd=tmp_path, env=env)
    try:
        check = [str(venv / "bin" / a) if a == "python" else a for a in healthcheck_argv()]
        check = [a.replace("127.0.0.1:8000", f"127.0.0.1:{port}") for a in check]
        deadline = time.monotonic() + 90
        while True:
            if subprocess.run(check, capture_output=True).returncode == 0:
                break
            assert server.poll() is None, "kdmr serve exited"
            assert time.monotonic() < deadline, "the health check never passed"
            time.sleep(0.5)
    finally:
        server.terminate()
        server.wait(timeout=20)
    assert (data / "runs.sqlite3").exists()
