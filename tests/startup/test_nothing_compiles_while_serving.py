"""No kernel compiles, and none is even loaded, while a server answers commands once its
background loading is done: the kinematics service's FK / IK / duration queries (single
poses, short and long batches), and moves through an arm server on the CR1 simulator (MVJ,
MOV, MVS: the envelope check, the path followed through IK, the motion model). While the
kernels are still loading, a move is served at once with their plain copies."""

from __future__ import annotations

import asyncio
import threading

import pytest

from armhand.client.cell import Cell
from armhand.kinematics import default_rv2a, matrix_to_xyzabc, wait_for_kernels
from armhand.kinematics._kernels import warming_here
from armhand.kinservice.serve_command import load_kernels
from armhand.kinservice.service import KinematicsService
from armhand.runtime import Node
from armhand.schemas import KeySpace
from tests.fixtures.arm_cell import READY_Q, arm_cell
from tests.fixtures.zenoh_helpers import connect_config, listen_config
from tests.startup.kernel_compiles import compiles_recorded, kernel_overloads

pytestmark = pytest.mark.timeout(120)
PREFIX = "armhand-startup-test"


async def _answered(call, timeout: float = 10.0):
    """The first answer of a query that needs no kernel, retried until the sessions meet."""
    async with asyncio.timeout(timeout):
        while True:
            try:
                return await call()
            except TimeoutError:
                continue


async def test_the_kinematics_service_compiles_nothing_while_answering(zenoh_endpoint):
    node = await Node.open(listen_config(zenoh_endpoint), KeySpace(PREFIX), "kin")
    KinematicsService().declare(node)
    load_kernels()  # what `armhand serve kin` runs once it is alive
    cell = Cell(await Node.open(connect_config(zenoh_endpoint), KeySpace(PREFIX), "client"))
    try:
        await _answered(lambda: cell.kin.hand_fk([[0.0] * 5] * 4))  # the hand's FK is numpy: no kernel
        arm = default_rv2a()
        q = [[-60.0 + 0.4 * i, 20.0, 100.0, 5.0, 40.0, 15.0] for i in range(300)]
        T, _ = arm.fk(q)
        poses = matrix_to_xyzabc(T).tolist()
        before = kernel_overloads()
        with compiles_recorded() as compiled:
            await cell.kin.arm_fk(q[0])
            await cell.kin.arm_fk(q[0], tool=[0.0, 0.0, 120.0, 0.0, 0.0, 0.0])
            await cell.kin.arm_fk(q[:3])
            await cell.kin.arm_fk(q)  # the parallel kernel
            await cell.kin.arm_ik(T[0].tolist())
            await cell.kin.arm_ik(poses[0])
            await cell.kin.arm_ik(poses[:3])
            await cell.kin.arm_ik(poses)
            await cell.kin.arm_duration(q[0], "mov", poses[5])
            await cell.kin.arm_duration(q[0], "mvs", poses[5])
        assert compiled == []
        assert kernel_overloads() == before
    finally:
        cell.close()
        node.close()


async def test_an_arm_server_compiles_nothing_while_moving(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        # The server and the simulator started loading their kernels as they came up.
        assert await asyncio.to_thread(wait_for_kernels, 100)
        arm = cell.arm
        T, _ = default_rv2a().fk(READY_Q)
        down = matrix_to_xyzabc(T)
        down[2] -= 40.0
        before = kernel_overloads()
        with compiles_recorded() as compiled:
            await arm.mvs(down.tolist())
            await arm.wait_stop(timeout_s=20)
            await arm.mvj([20.0, 30.0, 100.0, 0.0, 45.0, 0.0])
            await arm.wait_stop(timeout_s=20)
            await arm.mov(matrix_to_xyzabc(T).tolist())
            await arm.wait_stop(timeout_s=20)
        assert compiled == []
        assert kernel_overloads() == before


async def test_an_arm_server_moves_while_its_kernels_are_still_loading(tmp_path, zenoh_endpoint):
    """What a move meets in the first second of a server's life: another thread holds the
    loading. The move is checked, followed and timed with the plain copies, nothing waits
    for numba, and it runs to its end."""
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        assert await asyncio.to_thread(wait_for_kernels, 100)
        holder = threading.Thread(target=lambda: None)
        warming_here(True, holder)  # what load_in_background does for its thread
        try:
            T, _ = default_rv2a().fk(READY_Q)
            down = matrix_to_xyzabc(T)
            down[2] -= 30.0
            before = kernel_overloads()
            with compiles_recorded() as compiled:
                reply = await cell.arm.mvs(down.tolist())
                await cell.arm.wait_stop(timeout_s=20)
                await cell.arm.mvj([10.0, 30.0, 100.0, 0.0, 45.0, 0.0])
                await cell.arm.wait_stop(timeout_s=20)
            assert reply.get("predicted_s", 1.0) > 0
            assert compiled == [] and kernel_overloads() == before
            state = await cell.arm.state()
            assert abs(state["q"][0] - 10.0) < 0.01
        finally:
            warming_here(False, holder)
