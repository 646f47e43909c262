"""Real services for the scale tests: a one-node SLURM cluster and PostgreSQL + ``mlflow server``.

Both need root (Debian packages, daemons run as their own users). Missing packages are installed
with apt-get (``slurm-wlm munge``, ``postgresql``). Everything started here is stopped by the
PIDs it wrote (SLURM's pid files, the server's process group, ``pg_ctl stop``); nothing is found
or killed by name.
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

from tests.processes import stop_process_group
from vpcframe.testing.console import wait_until

_APT_UPDATED = False


class ServiceUnavailable(RuntimeError):
    """The service cannot be provided on this machine (not root, apt-get failed)."""


def _run(cmd: list[str], timeout: float = 120, **kwargs) -> subprocess.CompletedProcess:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return done


def require_root(what: str) -> None:
    if os.geteuid() != 0:
        raise ServiceUnavailable(f"{what} needs root (apt-get, daemons under their own users)")


def apt_install(packages: list[str]) -> None:
    """``apt-get install -y`` (after one ``apt-get update`` per session)."""
    global _APT_UPDATED
    if shutil.which("apt-get") is None:
        raise ServiceUnavailable(f"no apt-get to install {packages}")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    if not _APT_UPDATED:
        _run(["apt-get", "update", "-qq"], timeout=600, env=env)
        _APT_UPDATED = True
    _run(["apt-get", "install", "-y", "-qq", *packages], timeout=1200, env=env)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop_pid(pid: int, timeout: float = 30.0) -> None:
    """SIGTERM ``pid``, SIGKILL after ``timeout`` seconds if it is still there."""
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _read_pid(path: Path) -> int | None:
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


# --------------------------------------------------------------------------------------------
# SLURM


@dataclass
class SlurmCluster:
    """A running one-node cluster: partition ``debug``; ``env`` has ``SLURM_CONF`` set."""

    folder: Path
    conf: Path
    partition: str = "debug"
    started_munged: int | None = None
    pid_files: list[Path] = field(default_factory=list)

    @property
    def env(self) -> dict[str, str]:
        return {**os.environ, "SLURM_CONF": str(self.conf)}

    def stop(self) -> None:
        for pid_file in reversed(self.pid_files):
            pid = _read_pid(pid_file)
            if pid is not None:
                _stop_pid(pid)
        if self.started_munged is not None:
            _stop_pid(self.started_munged)


def _munge_works() -> bool:
    if shutil.which("munge") is None or shutil.which("unmunge") is None:
        return False
    cred = subprocess.run(["munge", "-n"], capture_output=True, timeout=10)
    if cred.returncode != 0:
        return False
    return subprocess.run(["unmunge"], input=cred.stdout, capture_output=True,
                          timeout=10).returncode == 0


def _start_munged() -> int | None:
    """Start munged (as user munge) unless one answers already; return the PID we started."""
    if _munge_works():
        return None
    if not Path("/etc/munge/munge.key").exists():
        _run(["mungekey", "-c"])
    _run(["install", "-d", "-o", "munge", "-g", "munge", "-m", "0755", "/run/munge"])
    _run(["runuser", "-u", "munge", "--", "/usr/sbin/munged"])
    wait_until(_munge_works, 30, "munged", interval=0.5)
    return _read_pid(Path("/run/munge/munged.pid"))


def slurm_conf_text(folder: Path, host: str, cpus: int, memory_mb: int) -> str:
    """A slurm.conf for one local node, no cgroups, no accounting, state under ``folder``."""
    return "\n".join([
        "ClusterName=local",
        f"SlurmctldHost={host}(127.0.0.1)",  # clients and slurmd reach slurmctld on loopback
        "SlurmUser=root",
        "SlurmdUser=root",
        "AuthType=auth/munge",
        "MpiDefault=none",
        "ProctrackType=proctrack/linuxproc",
        "TaskPlugin=task/none",
        "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core_Memory",
        "DefMemPerCPU=1024",
        "JobAcctGatherType=jobacct_gather/none",
        "AccountingStorageType=accounting_storage/none",
        "MailProg=/bin/true",
        # bind the daemons to the address the node resolves to (NodeAddr, loopback), not all
        "CommunicationParameters=NoInAddrAny,NoCtldInAddrAny",
        "ReturnToService=2",
        f"StateSaveLocation={folder}/state",
        f"SlurmdSpoolDir={folder}/spool",
        f"SlurmctldPidFile={folder}/slurmctld.pid",
        f"SlurmdPidFile={folder}/slurmd.pid",
        f"SlurmctldLogFile={folder}/slurmctld.log",
        f"SlurmdLogFile={folder}/slurmd.log",
        f"SlurmctldPort={free_port()}",
        f"SlurmdPort={free_port()}",
        f"NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={memory_mb} State=UNKNOWN",
        "PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP",
        "",
    ])


def start_slurm(folder: Path, timeout: float = 120) -> SlurmCluster:
    """Install (if needed) and start munged, slurmctld and slurmd for this host."""
    require_root("a local SLURM cluster")
    needed = ["slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "munged"]
    if any(shutil.which(b) is None and not Path(f"/usr/sbin/{b}").exists() for b in needed):
        apt_install(["slurm-wlm", "munge"])
    folder.mkdir(parents=True, exist_ok=True)
    for sub in ("state", "spool"):
        (folder / sub).mkdir(exist_ok=True)
    host = socket.gethostname().split(".")[0]
    with open("/proc/meminfo") as f:
        total_kb = int(next(line for line in f if line.startswith("MemTotal")).split()[1])
    memory_mb = max(1024, total_kb // 1024 - 1024)
    conf = folder / "slurm.conf"
    conf.write_text(slurm_conf_text(folder, host, os.cpu_count() or 1, memory_mb))
    cluster = SlurmCluster(folder, conf)
    try:
        cluster.started_munged = _start_munged()
        env = cluster.env
        _run(["slurmctld", "-i", "-f", str(conf)], env=env)
        cluster.pid_files.append(folder / "slurmctld.pid")
        _run(["slurmd", "-f", str(conf)], env=env)
        cluster.pid_files.append(folder / "slurmd.pid")

        def idle() -> bool:
            out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                                 env=env, timeout=20)
            return out.returncode == 0 and out.stdout.strip() == "idle"

        wait_until(idle, timeout, "the SLURM node (sinfo says idle)", interval=0.5)
    except BaseException:
        cluster.stop()
        raise
    return cluster


# --------------------------------------------------------------------------------------------
# PostgreSQL + mlflow server


@dataclass
class MlflowServer:
    """``mlflow server`` on a PostgreSQL backend; ``uri`` is its ``http://`` tracking URI."""

    uri: str
    folder: Path
    pg_data: Path
    pg_ctl: str
    process: subprocess.Popen | None = None
    log_path: Path | None = None
    pg_port: int | None = None

    def create_database(self, name: str) -> str:
        """A new database ``name`` in the server's PostgreSQL; its SQLAlchemy URL."""
        _run(["runuser", "-u", "postgres", "--", str(Path(self.pg_ctl).with_name("createdb")),
              "-h", "127.0.0.1", "-p", str(self.pg_port), "-U", "postgres", name])
        return f"postgresql+psycopg2://postgres@127.0.0.1:{self.pg_port}/{name}"

    def stop(self) -> None:
        if self.process is not None:
            stop_process_group(self.process)  # the server and its workers
            self.process = None
        if self.pg_data.exists():
            subprocess.run(["runuser", "-u", "postgres", "--", self.pg_ctl, "-D", str(self.pg_data),
                            "-m", "fast", "-w", "stop"], capture_output=True, timeout=120)
        shutil.rmtree(self.folder, ignore_errors=True)


def _pg_bin() -> Path | None:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    return Path(found[-1]).parent if found else None


def _healthy(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=5) as response:
            return response.status == 200
    except OSError:
        return False


def start_mlflow_server(timeout: float = 300) -> MlflowServer:
    """Start PostgreSQL (a fresh cluster in a temporary folder) and ``mlflow server`` on it,
    in its own process group, with a local artifact root; wait until ``/health`` answers."""
    require_root("PostgreSQL")
    if _pg_bin() is None:
        apt_install(["postgresql"])
    pg_bin = _pg_bin()
    if pg_bin is None:
        raise ServiceUnavailable("postgresql installed but no initdb under /usr/lib/postgresql")
    folder = Path(tempfile.mkdtemp(prefix="vpcframe-pg-"))  # outside pytest's 0700 basetemp
    os.chmod(folder, 0o755)
    pg_data = folder / "data"
    pg_data.mkdir()
    shutil.chown(pg_data, "postgres", "postgres")
    server = MlflowServer("", folder, pg_data, str(pg_bin / "pg_ctl"))
    try:
        as_postgres = ["runuser", "-u", "postgres", "--"]
        _run([*as_postgres, str(pg_bin / "initdb"), "-D", str(pg_data), "-U", "postgres",
              "--auth=trust", "-E", "UTF8"], timeout=300)
        pg_port = server.pg_port = free_port()
        _run([*as_postgres, server.pg_ctl, "-D", str(pg_data), "-l", str(pg_data / "server.log"),
              "-w", "-o", f"-p {pg_port} -k /tmp -c listen_addresses=127.0.0.1", "start"],
             timeout=300)
        _run([*as_postgres, str(pg_bin / "createdb"), "-h", "127.0.0.1", "-p", str(pg_port),
              "-U", "postgres", "mlflow"])
        port = free_port()
        artifacts = folder / "artifacts"
        artifacts.mkdir()
        mlflow = str(Path(sys.executable).with_name("mlflow"))
        cmd = [mlflow, "server",
               "--backend-store-uri", f"postgresql+psycopg2://postgres@127.0.0.1:{pg_port}/mlflow",
               "--artifacts-destination", str(artifacts),
               "--host", "127.0.0.1", "--port", str(port), "--workers", "1"]
        env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
        server.log_path = folder / "mlflow-server.log"
        with open(server.log_path, "wb") as log:
            server.process = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                              start_new_session=True, cwd=folder)
        server.uri = f"http://127.0.0.1:{port}"

        def up() -> bool:
            if server.process.poll() is not None:
                raise RuntimeError("mlflow server exited:\n" + server.log_path.read_text()[-3000:])
            return _healthy(server.uri + "/health")

        wait_until(up, timeout, f"mlflow server at {server.uri}", interval=1.0)
    except BaseException:
        server.stop()
        raise
    return server
