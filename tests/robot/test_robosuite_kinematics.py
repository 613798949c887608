"""The arm's damped least-squares Jacobian: its formula, and the same bits whatever the number
of BLAS threads (LAPACK's inverse differed, so episodes depended on the machine's cores)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("robosuite")
pytestmark = pytest.mark.robot

import mujoco  # noqa: E402

from qlap_cli import assemble  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "robosuite" / "two_block.yaml"

# dq_dp at the first transport state of seed 3, in full precision.
PROBE = f"""
from qlap_cli import assemble
domain = assemble.domain(assemble.scenario({str(SCENARIO)!r}))
world = domain.reset(3)
print(domain._kinematics.dq_dp(world.ego.q).tolist())
"""


@pytest.fixture(scope="module")
def domain_and_q():
    domain = assemble.domain(assemble.scenario(SCENARIO))
    return domain, domain.reset(3).ego.q


def test_dq_dp_is_the_damped_pseudo_inverse_of_the_site_jacobian(domain_and_q):
    domain, q = domain_and_q
    kin = domain._kinematics
    got = kin.dq_dp(q)
    jacp, jacr = np.zeros((3, kin.model.nv)), np.zeros((3, kin.model.nv))
    mujoco.mj_jacSite(kin.model, kin.data, jacp, jacr, kin.site)
    J = np.vstack((jacp[:, kin.dofs], jacr[:, kin.dofs]))
    want = J.T @ np.linalg.inv(J @ J.T + kin.DAMPING**2 * np.eye(6))
    np.testing.assert_allclose(got, want[:, :3], rtol=1e-12, atol=1e-12)


def test_dq_dp_gives_the_same_bits_with_one_blas_thread(domain_and_q):
    domain, q = domain_and_q
    env = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PATH": ""}
    done = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, env=env
    )
    assert done.stdout.strip() == str(domain._kinematics.dq_dp(q).tolist())
