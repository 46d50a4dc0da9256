#!/usr/bin/python3
"""scripts/cohort --slurm on a single-node Slurm cluster this test starts itself, as root and
without systemd: munged with a generated key, slurmctld and slurmd with a generated slurm.conf
(node localhost, 2 CPUs, one partition), everything in a temporary folder, the daemons in the
foreground as children of the test and stopped by their pids at the end, also on failure.
  1. the 3-case cohort of test_cohort.py as one job array: every case's record names its
     array task, and every artefact equals the one local make built (DIR/local, the fixture of
     test_cohort.py) byte for byte, less what measures the run (timings/, the reports' times,
     rates, memory peaks and thread counts, the histories' wall_time_s column, report.html's wall
     times and timings section) and the cohort folder's own path, which the reports name;
  2. a second call submits nothing (every case up to date) and rewrites no artefact.

  test_cohort_slurm.py --bin BUILD/bin --work DIR
Exit 77 (skipped) when not root or when Slurm or munge is not installed (scripts/install-deps).
"""
import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
from cohort_fixture import artefacts, cohort, write_table  # noqa: E402

DAEMONS = ["munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scancel"]
# Fields of the JSON reports that measure the run (times, rates, memory, threads), not its result.
VOLATILE_KEYS = {"timings_s", "wall_time_s", "cpu_time_s", "real_time_factor", "evaluations_per_s", "threads",
                 "ranks", "memory"}


def free_ports(n):
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def slurm_conf(tmp, ctld_port, slurmd_port):
    return f"""ClusterName=endoproto-test
SlurmctldHost=localhost
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={tmp}/run/munge.socket
StateSaveLocation={tmp}/state
SlurmdSpoolDir={tmp}/spool
SlurmctldPidFile={tmp}/run/slurmctld.pid
SlurmdPidFile={tmp}/run/slurmd.pid
SlurmctldLogFile={tmp}/log/slurmctld.log
SlurmdLogFile={tmp}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
"""


class Cluster:
    """munged, slurmctld and slurmd in the foreground, children of this process."""

    def __init__(self):
        self.tmp = tempfile.mkdtemp(prefix="endoproto-slurm-")
        self.procs = []
        os.chmod(self.tmp, 0o755)  # munged wants its socket's folders searchable by all
        for d, mode in (("munge", 0o700), ("run", 0o755), ("state", 0o700), ("spool", 0o700), ("log", 0o755)):
            os.mkdir(os.path.join(self.tmp, d), mode)
        self.conf = os.path.join(self.tmp, "slurm.conf")
        with open(self.conf, "w") as f:
            f.write(slurm_conf(self.tmp, *free_ports(2)))
        self.env = dict(os.environ, SLURM_CONF=self.conf)

    def start(self):
        t, key = self.tmp, os.path.join(self.tmp, "munge", "munge.key")
        subprocess.run(["mungekey", "--create", f"--keyfile={key}"], check=True)
        self.spawn(["munged", "-F", f"--key-file={key}", f"--socket={t}/run/munge.socket",
                    f"--pid-file={t}/run/munged.pid", f"--log-file={t}/log/munged.log",
                    f"--seed-file={t}/munge/munged.seed"])
        self.wait_for(lambda: os.path.exists(f"{t}/run/munge.socket"), "munged's socket")
        self.spawn(["slurmctld", "-D", "-i", "-f", self.conf])
        self.spawn(["slurmd", "-D", "-N", "localhost", "-f", self.conf])
        self.wait_for(lambda: subprocess.run(["sinfo", "-h", "-o", "%t"], env=self.env, capture_output=True,
                                             text=True).stdout.strip() == "idle", "the node to be idle")

    def spawn(self, cmd):
        log = open(os.path.join(self.tmp, "log", os.path.basename(cmd[0]) + ".out"), "w")
        self.procs.append(subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT))

    def wait_for(self, ready, what, seconds=30):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if any(p.poll() is not None for p in self.procs):
                break
            if ready():
                return
            time.sleep(0.2)
        raise RuntimeError(f"waiting for {what}: not ready after {seconds} s or a daemon exited\n" + self.logs())

    def logs(self):
        text = []
        for f in sorted(os.listdir(os.path.join(self.tmp, "log"))):
            with open(os.path.join(self.tmp, "log", f), errors="replace") as fh:
                text.append(f"--- {f}\n" + "".join(fh.readlines()[-15:]))
        return "\n".join(text)

    def stop(self):
        """Cancels what still runs on this cluster (after a failure: its job steps outlive slurmd),
        then stops the daemons by their pids, the last started first."""
        if len(self.procs) == 3 and all(p.poll() is None for p in self.procs):
            subprocess.run(["scancel", "--full", "--user=root"], env=self.env, capture_output=True)
            end = time.monotonic() + 15
            while time.monotonic() < end and subprocess.run(["squeue", "-h"], env=self.env, capture_output=True,
                                                            text=True).stdout.strip():
                time.sleep(0.5)
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        shutil.rmtree(self.tmp, ignore_errors=True)


def without_volatile(x):
    if isinstance(x, dict):
        return {k: without_volatile(v) for k, v in x.items() if k not in VOLATILE_KEYS}
    if isinstance(x, list):
        return [without_volatile(v) for v in x]
    return x


def report_less_timings(text):
    """report.html without its timings section and the cells of its 'wall' columns."""
    text = text.split('<h2 id="timings">')[0]

    def drop_wall_columns(table):
        header = re.findall(r"<th>(.*?)</th>", table.group(0))
        walls = {i for i, h in enumerate(header) if "wall" in h}
        rows = re.findall(r"<tr>(.*?)</tr>", table.group(0))
        cells = [re.findall(r"<t[hd]>(.*?)</t[hd]>", r) for r in rows]
        return "".join("|".join(c for i, c in enumerate(r) if i not in walls) + "\n" for r in cells)
    return re.sub(r"<table>.*?</table>", drop_wall_columns, text, flags=re.S)


def history_less_timings(text):
    """An optimiser history without its wall_time_s column (the last)."""
    lines = text.splitlines()
    if not lines or not lines[0].endswith(",wall_time_s"):
        return text
    return "\n".join(ln.rsplit(",", 1)[0] for ln in lines)


def comparable(path, folder, reference_folder):
    """The file's content less what measures the run, with its cohort folder's path in text
    replaced by the reference build's (reports name their inputs' paths)."""
    if "/timings/" in path:
        return None
    with open(path, "rb") as f:
        data = f.read()
    if not path.endswith((".json", ".csv", ".html")):
        return data
    text = data.decode().replace(folder + "/", reference_folder + "/")
    if path.endswith(".json"):
        return without_volatile(json.loads(text))
    if path.endswith("report.html"):
        return report_less_timings(text)
    return history_less_timings(text) if path.endswith("-history.csv") else text


def compare_trees(local, slurm, names):
    """The artefacts that differ between the two builds, or exist in one only."""
    a = {k for k in artefacts(local) if k.split(os.sep)[0] in names}
    b = {k for k in artefacts(slurm) if k.split(os.sep)[0] in names}
    diffs = sorted(a ^ b)
    for k in sorted(a & b):
        if comparable(os.path.join(local, k), local, local) != comparable(os.path.join(slurm, k), slurm, local):
            diffs.append(k)
    return diffs, len(a & b)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True, help="test_cohort.py's work folder")
    a = ap.parse_args()
    if os.geteuid() != 0:
        print("skipped: the test starts slurmd and slurmctld as root")
        sys.exit(77)
    missing = [d for d in DAEMONS if not shutil.which(d, path=os.environ.get("PATH", "") + ":/usr/sbin")]
    if missing:
        print(f"skipped: {' '.join(missing)} not installed (scripts/install-deps installs slurm and munge)")
        sys.exit(77)
    work = os.path.abspath(a.work)
    local, out = os.path.join(work, "local"), os.path.join(work, "slurm")
    names = ["s1", "s2", "y1"]
    if not all(os.path.isfile(os.path.join(local, n, "report.html")) for n in names):
        sys.exit(f"FAIL: no local build of the cohort in {local} (test_cohort.py makes it)")
    table = write_table(work, s2_target_branch="0")
    subprocess.run(["rm", "-rf", out], check=True)
    failures, seconds = [], {}
    cluster = Cluster()
    os.environ["SLURM_CONF"] = cluster.conf
    # ctest's timeout sends SIGTERM: the daemons are stopped then too (the finally below).
    signal.signal(signal.SIGTERM, lambda *_: sys.exit("FAIL: terminated (timeout?)"))
    try:
        t0 = time.monotonic()
        cluster.start()
        seconds["cluster start"] = time.monotonic() - t0

        # 1. The job array builds what local make built.
        t0 = time.monotonic()
        r = cohort(a.bin, table, out, "--slurm", "--partition=test --cpus-per-task=1", "--poll", "1")
        seconds["job array"] = time.monotonic() - t0
        if r.returncode != 0 or "submitted job array" not in r.stdout:
            failures.append(f"job array: exit {r.returncode}\n{r.stdout}{r.stderr}\n" + cluster.logs())
        for n in names:
            with open(os.path.join(out, "cohort", "status", n + ".json")) as f:
                record = json.load(f)
            if record["exit"] != 0 or not re.match(r"^\d+_[0-2]$", record["slurm_task"]):
                failures.append(f"case {n}: record {record}, expected exit 0 in a task of the array")
        diffs, same = compare_trees(local, out, names)
        if diffs:
            failures.append(f"the job array's artefacts differ from local make's: {diffs}")

        # 2. A second call submits nothing.
        built = artefacts(out)
        t0 = time.monotonic()
        r = cohort(a.bin, table, out, "--slurm", "--partition=test", "--poll", "1")
        seconds["second call"] = time.monotonic() - t0
        if r.returncode != 0 or "3 up to date, 0 to run" not in r.stdout or "submitted" in r.stdout:
            failures.append(f"second call: exit {r.returncode}, expected nothing submitted:\n{r.stdout}")
        if artefacts(out) != built:
            failures.append("second call rewrote artefacts")
    except (RuntimeError, subprocess.CalledProcessError) as e:
        failures.append(str(e))
    finally:
        cluster.stop()

    for f in failures:
        print("FAIL:", f)
    if failures:
        sys.exit(1)
    print(f"cohort (Slurm): {same} artefacts equal to local make's; "
          + ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
