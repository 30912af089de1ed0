"""Speed of the whole stiffness chain (Jacobian -> K -> K_fd -> tangent section -> V_f).

Evaluates 10,000 random poses of the shipped robot with the batched path, and a plain per-pose
loop (Pinocchio's Jacobian, then numpy.linalg one pose at a time, as a script would do it) in the
same run; prints poses/s for both (median of repeats) and their ratio, and checks that both give
the same V_f. Runs on one core (BLAS threads pinned to 1). Issue 2 asks for at least 200,000
poses/s for the batched path.

    python benchmarks/bench_stiffness_chain.py [--poses N] [--repeats R]
"""

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from fsw_ident.files.shipped import DEFAULT_ROBOT  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402
from fsw_ident.model.stiffness_file import nominal_stiffness_path, read_stiffness  # noqa: E402
from fsw_plan.index.evaluate import pose_stiffness  # noqa: E402

TARGET = 200_000


def batched(robot, k_theta, q, normals):
    return pose_stiffness(robot.jacobian(q), k_theta, normals).vf


def per_pose_loop(robot, k_theta, q, normals):
    model = robot.pin_model
    data = model.createData()
    frame = model.getFrameId(robot.tcp_frame)
    out = np.empty(len(q))
    for k in range(len(q)):
        jacobian = pin.computeFrameJacobian(model, data, q[k], frame, pin.LOCAL_WORLD_ALIGNED)
        inverse = np.linalg.inv(jacobian)
        k_fd = (inverse.T @ k_theta @ inverse)[:3, :3]
        n = normals[k]
        helper = np.eye(3)[np.argmin(np.abs(n))]
        u = np.cross(n, helper)
        u /= np.linalg.norm(u)
        basis = np.column_stack([u, np.cross(n, u)])
        # (K^T K)^-1 restricted to the plane, without squaring K's condition number
        mapped = np.linalg.solve(k_fd.T, basis)
        eigenvalues = np.linalg.eigvalsh(mapped.T @ mapped)
        lambda_t1 = 1e-3 / np.sqrt(eigenvalues[0])
        lambda_t3 = 1e-3 / np.linalg.norm(np.linalg.solve(k_fd.T, n))
        out[k] = np.hypot(lambda_t1, lambda_t3) * np.exp(-abs(lambda_t1 / lambda_t3 - 0.75))
    return out


def rate(function, count, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return count / statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    robot = load_robot(DEFAULT_ROBOT)
    k_theta = read_stiffness(nominal_stiffness_path(DEFAULT_ROBOT)).matrix()
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.lower_limits, robot.upper_limits, size=(2 * args.poses, 6))
    well_conditioned = np.linalg.cond(robot.jacobian(q)) < 1e4  # away from singular poses
    q = q[well_conditioned][:args.poses]
    normals = rng.normal(size=(args.poses, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)

    fast, slow = batched(robot, k_theta, q, normals), per_pose_loop(robot, k_theta, q, normals)
    positive = (fast > 0) & (slow > 0)  # V_f underflows to 0 where lambda_t1 >> lambda_t3
    agreement = float(np.max(np.abs(fast[positive] / slow[positive] - 1)))
    batched_rate = rate(lambda: batched(robot, k_theta, q, normals), args.poses, args.repeats)
    loop_rate = rate(lambda: per_pose_loop(robot, k_theta, q, normals), args.poses,
                     max(1, args.repeats // 3))
    print(f"stiffness chain on {args.poses} poses of {robot.name}, one core:")
    print(f"  batched path   {batched_rate:12,.0f} poses/s (median of {args.repeats})")
    print(f"  per-pose loop  {loop_rate:12,.0f} poses/s (Pinocchio + numpy.linalg, baseline)")
    print(f"  ratio          {batched_rate / loop_rate:12.1f} x")
    print(f"  target         {TARGET:12,} poses/s: {'met' if batched_rate >= TARGET else 'NOT met'}")
    print(f"  largest relative V_f difference between the two paths: {agreement:.1e} "
          f"({np.count_nonzero(~positive)} poses with V_f = 0 in either)")


if __name__ == "__main__":
    main()
