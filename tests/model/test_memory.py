"""A scene larger than the machine's memory is refused before it starts, with the estimate."""

import pytest
import yaml

from granular import cli
from granular.model import generate
from granular.model import memory as resources
from granular.model.scene import Scene


def test_estimate_grows_linearly_and_friction_costs_more():
    """The estimate is linear in N, and friction's tangential history adds to it."""
    a = resources.memory_estimate(1000, True)
    assert resources.memory_estimate(4000, True) == 4 * a
    assert resources.memory_estimate(1000, False) < a


def test_huge_scene_refused_before_any_allocation(monkeypatch):
    """With 1 GiB available a million-particle scene is refused by generation, naming the key,
    the estimate and what is available."""
    monkeypatch.setattr(resources, "available_memory", lambda: 2 ** 30)
    sc = Scene.from_mapping({"particles": {"count": 1_000_000}, "contact": {"friction": 0.3}})
    with pytest.raises(resources.ResourceError) as info:
        generate.particles(sc)
    msg = str(info.value)
    assert "particles.count" in msg and "1000000" in msg and "1.0 GiB" in msg
    assert f"{resources.memory_estimate(10**6, True, 6) / 2**30:.1f} GiB" in msg


def test_cli_refuses_a_scene_larger_than_this_machine(tmp_path, capsys):
    """On this machine (2-core, 24 GiB class) 50 million frictional particles are refused with
    exit status 2 and no output file."""
    f = tmp_path / "huge.yaml"
    f.write_text(yaml.safe_dump({"particles": {"count": 50_000_000},
                                 "contact": {"friction": 0.3}}))
    out = tmp_path / "initial.nc"
    assert cli.main(["run", str(f), "--stage", "generate", "--out", str(out)]) == 2
    assert not out.exists()
    assert "too large for this machine" in capsys.readouterr().err


def test_a_slurm_job_has_the_memory_of_its_allocation():
    """Inside a SLURM job the memory a run may use is at most the job's allocation
    (SLURM_MEM_PER_NODE, MB; or per CPU times the CPUs), not the node's free memory."""
    from granular.model.memory import available_memory
    machine = available_memory({})
    assert available_memory({"SLURM_MEM_PER_NODE": "100"}) == min(machine, 100 * 2 ** 20)
    per_cpu = {"SLURM_MEM_PER_CPU": "50", "SLURM_CPUS_PER_TASK": "3"}
    assert available_memory(per_cpu) == min(machine, 150 * 2 ** 20)
