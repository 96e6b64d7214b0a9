"""The bench's dam break in SPlisHSPlasH (`cargo xtask bench peers`; pysplishsplash
2.19.0 from PyPI).

The scene of the project's own `cases/dam-break` as `cargo xtask bench` runs it: a
water column a x 2a (a = 0.05715 m) at a/dx = 100 (20,000 fluid particles) in a tank
15a x 3a, the Tait EOS with gamma = 7 and c0 = 15 m/s (stiffness rho0 c0^2 / gamma),
nu = 5e-4 m^2/s (standard viscosity), gravity 9.81 m/s^2, from t = 0 at the project's
own mean time step (passed in; CFL off). SPlisHSPlasH's WCSPH (Becker & Teschner 2007)
in 2D with Akinci et al. (2012) wall particles sampled on the tank, and its 2D Wendland
C2 kernel; SPlisHSPlasH fixes the support at four particle radii (2 dx), so a particle
has about 9 neighbours where the project's h = sqrt(2) dx gives about 22: compare
pair interactions per second as well as particle-steps. One evaluation of the forces a
step (semi-implicit Euler). Prints one JSON line; the timed span runs from the end of
the first step to the end of the last (the scene's sampling and setup excluded).

usage: python splishsplash_dam_break.py DT END OUTPUT_DIR
(the wheel's extension needs the system's libGL preloaded: LD_PRELOAD=.../libGL.so.1)
"""

import json
import os
import sys
import time

import pysplishsplash as sph

A = 0.05715  # m: column width
CELLS = 100  # a / dx
DX = A / CELLS
RADIUS = DX / 2
LENGTH, HEIGHT = 15 * A, 3 * A
RHO0, C0, GAMMA, NU = 1000.0, 15.0, 7.0, 5e-4
DT, END, OUT = float(sys.argv[1]), float(sys.argv[2]), os.path.abspath(sys.argv[3])

box = os.path.join(os.path.dirname(sys.executable), "data/models/UnitBox.obj")
scene = {
    "Configuration": {
        "sim2D": True, "particleRadius": RADIUS, "simulationMethod": 0, "gravitation": [0, -9.81, 0],
        "cflMethod": 0, "timeStepSize": DT, "stiffness": RHO0 * C0**2 / GAMMA, "exponent": GAMMA,
        "boundaryHandlingMethod": 0, "enableZSort": False, "numberOfStepsPerRenderUpdate": 1,
    },
    "Materials": [{"id": "Fluid", "density0": RHO0, "viscosityMethod": 1, "Standard viscosity": {"viscosity": NU}}],
    "RigidBodies": [{
        "geometryFile": box, "translation": [LENGTH / 2, HEIGHT / 2, 0], "scale": [LENGTH, HEIGHT, 1],
        "isDynamic": False, "isWall": True, "mapInvert": True,
    }],
    # Particle centres at (i + 1/2) dx, as in the project's lattice.
    "FluidBlocks": [{"denseMode": 0, "start": [-RADIUS, -RADIUS, -0.5], "end": [A + RADIUS, 2 * A + RADIUS, 0.5]}],
}
os.makedirs(OUT, exist_ok=True)
scene_file = os.path.join(OUT, "dam-break.json")
with open(scene_file, "w") as f:
    json.dump(scene, f)

base = sph.Exec.SimulatorBase()
# argv[0] is the program's name: without it --no-gui is skipped and the run crashes.
base.init(["bench", "--no-gui", "--no-cache", "--stopAt", str(END), "--output-dir", OUT, scene_file], "bench")
ends = []
info = {}


def after_step():
    ends.append(time.perf_counter())
    if sph.TimeManager.getCurrent().getTime() > END - DT / 2:
        final_state()
    if len(ends) > 1:
        return
    sim = sph.Simulation.getCurrent()
    # 2D mode starts on the cubic spline; the scene keys do not reach the kernel.
    sim.setValueInt(sim.KERNEL_METHOD, sim.ENUM_KERNEL_WENDLANDQUINTICC2_2D)
    sim.setValueInt(sim.GRAD_KERNEL_METHOD, sim.ENUM_GRADKERNEL_WENDLANDQUINTICC2_2D)
    fluid = sim.getFluidModel(0)
    n = fluid.numActiveParticles()
    neighbours = sum(sim.numberOfNeighbors(0, s, i) for s in range(sim.numberOfPointSets()) for i in range(n))
    info.update({
        "fluid": n, "walls": sum(sim.getBoundaryModel(b).numberOfParticles() for b in range(sim.numberOfBoundaryModels())),
        "neighbours_per_fluid": neighbours / n, "support_over_dx": sim.getSupportRadius() / DX,
    })
    ends[0] = time.perf_counter()  # the count above is not the peer's time


def final_state():
    """How far the fluid reaches along x, m, and its largest speed, m/s (after the timed span)."""
    fluid = sph.Simulation.getCurrent().getFluidModel(0)
    n = fluid.numActiveParticles()
    info["front_m"] = max(float(fluid.getPosition(i)[0]) for i in range(n))
    info["max_speed"] = max(float(sum(c * c for c in fluid.getVelocity(i)[:2])) ** 0.5 for i in range(n))


base.setTimeStepCB(after_step)
base.run()
print(json.dumps({
    "code": "SPlisHSPlasH 2.19.0", **info, "steps": len(ends) - 1, "wall_seconds": ends[-1] - ends[0],
    "evaluations_per_step": 1, "method": "WCSPH (Becker & Teschner 2007), Akinci et al. (2012) wall particles",
    "kernel": "Wendland C2 (2D), support 2 dx",
}))
