"""The fast highway-env engine: highway-env's own classes and rules, with their hot paths made cheap.

Stock highway-env spends most of a step in two quadratic loops. Every vehicle asks
``Road.neighbour_vehicles`` for its leader and follower, which localises *every other*
vehicle on the query lane (``lane.local_coordinates``) - O(N^2) projections per simulation
step, the same ones again for each asker. Then ``Road.step`` tests every pair of vehicles for
contact, each test paying a numpy norm before it can say "far apart".

This engine keeps every model, rule and floating-point operation and changes only how often
the same values are computed:

* **Neighbours**: between a vehicle's move and the next simulation step nothing moves it, so
  its lane coordinates on a lane are computed once (its own closest-lane search records them)
  and shared by every query; each lane's on-lane set is built once per decision phase. The
  leader/follower scan runs over those values in the stock order, with the stock
  comparisons, so ties resolve exactly as stock does.
* **Contacts**: a conservative broad phase (pair distances in plain floats or numpy) skips the
  pairs that stock's own spherical pre-check would reject, and a second one (the two rectangles'
  separating axes, from centres and half extents) the pairs its rectangle test would find apart,
  each with a margin far above rounding error; the remaining pairs go through a faithful copy of
  highway-env's collision test that computes each rectangle once, in the stock order (impacts
  overwrite, so order matters) (:mod:`.contacts`, :mod:`.collisions`).
* **Lanes**: ``get_closest_lane_index`` skips lanes whose bounding box is farther than the best
  distance found so far (a lower bound of highway-env's lane distance), and evaluates the
  others with highway-env's own ``distance_with_heading`` formula, first minimum winning as in
  stock; a vehicle still within 1.75 m of its previous lane looks only at the lanes that can
  come that close to it (:mod:`.network`); a vehicle certainly off a lane is not projected onto
  it (:mod:`.geometry`).
* **Numpy scalar overhead**: ``np.clip`` on a scalar is answered by two comparisons where every
  numpy version agrees (ties and NaN still go to its ufunc), a vehicle's move is added to its
  position's two floats, and ABC ``isinstance`` checks are answered once per class
  (:mod:`.vehicles`); transcendentals, ``np.power`` and dot products stay numpy's.

The requirement is identical trajectories - every vehicle's position, heading and speed,
bit for bit, at every simulation step - against stock highway-env 1.12.1. Tests check it on
every shipped highway-env scenario (``tests/rollout/test_engine_check.py``), and
``benchmarks/sim_throughput.py`` checks it while it measures.

The engine is switched on per environment by :func:`accelerate`, after each reset and step: it
re-classes the road, its network and highway-env's IDM and MDP vehicles to their fast twins
(:mod:`drive_il.sim.fast.road`, :mod:`drive_il.sim.fast.network`, :mod:`drive_il.sim.fast.vehicles`).
Deep copies keep the classes, so simulator clones (lookahead, AggreVaTe) run fast too.
"""

from __future__ import annotations

from highway_env.road.road import Road, RoadNetwork

from drive_il.sim.fast.network import FastRoadNetwork
from drive_il.sim.fast.road import FastRoad, lane_coordinates
from drive_il.sim.fast.vehicles import FAST_VEHICLE_CLASSES


def accelerate(env) -> None:
    """Put highway-env environment ``env`` on the fast engine, in place; idempotent.

    Call it after every reset and every step: environments that spawn vehicles mid-episode
    (intersections) get stock ones, swapped here before they next act. Only exact stock classes
    are swapped; a subclass of them (or any class this engine does not know) is left stock,
    which is slower but still exact.
    """
    road = env.road
    if type(road) is Road:
        road.__class__ = FastRoad
    if isinstance(road, FastRoad):
        road.forget()  # the environment may have moved or replaced vehicles since the last step
    if type(road.network) is RoadNetwork:
        road.network.__class__ = FastRoadNetwork
        road.network._geometry = None
    for vehicle in road.vehicles:
        fast = FAST_VEHICLE_CLASSES.get(type(vehicle))
        if fast is not None:
            vehicle.__class__ = fast


def is_fast(env) -> bool:
    """Whether ``env`` runs on the fast engine."""
    return isinstance(env.road, FastRoad)


__all__ = ["FastRoad", "FastRoadNetwork", "accelerate", "is_fast", "lane_coordinates"]
