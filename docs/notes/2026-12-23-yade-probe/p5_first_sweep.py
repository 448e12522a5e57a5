# The sweep a body's first collider box gets when the scene's first collider run comes at step N
# (a scene built again at step N, as `dempar window` builds YADE's): run with
#   yade -n -x p5_first_sweep.py FACTOR N
# and it prints each body's bound.sweepLength after one step. YADE 2023.02a gave verletDist
# (0.5 mm here) for N = 0, and FACTOR * verletDist for N = 1, 2, 5, 7, 50 and 1000 (FACTOR 0.1,
# 0.3 and 0). docs/windows.md, "The collider at the first step".
import sys
from yade import utils

factor, n = float(sys.argv[-2]), int(sys.argv[-1])
O.materials.append(FrictMat(young=1e8, density=2600))
for x, y in [(0.003, 0.001), (0.0055, 0.001), (0.05, 0.02), (-0.01, 0.0)]:
    O.bodies.append(utils.sphere((x, y, 0), 0.001))
O.bodies[0].state.vel = Vector3(0, -0.006, 0)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()], minSweepDistFactor=factor),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()], [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.2),
]
O.dt = 1e-6
O._sceneObj.updateAttrs({'iter': n, 'time': n * 1e-6})
O.run(1, True)
for b in O.bodies:
    print(b.id, repr(b.bound.sweepLength), b.bound.refPos, b.bound.lastUpdateIter)
