r"""Self-collision of a planned arm motion: the arm's distance to the rest of the robot (ROS-free).

The geometry is the robot model's own collision geometry, read by Pinocchio [1]_ from the same
file the kinematics load (``pinocchio.buildGeomFromUrdfString`` for a URDF such as a
``/robot_description``, ``pinocchio.buildGeomFromMJCF`` for an MJCF), every mesh replaced by its
convex hull, so that coal's GJK/EPA gives a *signed* distance (negative: the penetration depth).
A model without collision geometry (or whose meshes cannot be found) gives no
:class:`SelfCollision`: :func:`from_urdf` / :func:`from_mjcf` return None and say why.

The pairs checked are every collision geometry of the moving arm (the links below the arm's
first joint: upper arm, forearm, wrist, hand and fingers) against every other one of the robot
(torso, waist, pelvis, legs, head, the other arm), except

- adjacent pairs: the two links are joined by one joint (the shoulder's first link and the chest
  it is mounted on), and
- pairs already in contact (closer than ``home_contact``) at the robot's home configuration,
  which the hardware holds by construction.

A path (the plan's joint configurations :math:`q_k` at times :math:`t_k`) is clear when every
pair is at least ``margin`` apart at every sample *and between the samples*. Between two samples
no point of the arm moves further than

.. math::

    \delta_k = \sum_j r_j \, |q_{k+1,j} - q_{k,j}|

(:math:`r_j` the largest distance from joint :math:`j`'s origin to any point of the geometry it
moves, bounded configuration-free by the rigid segments between the joints plus each geometry's
bounding sphere; 1 for a prismatic joint), and the minimum distance :math:`d` is 1-Lipschitz in
the points' displacement, so on the joint-space segment between the samples

.. math::

    d(s) \ge \max(d_k - s\,\delta_k,\; d_{k+1} - (1 - s)\,\delta_k)
         \ge \tfrac12 (d_k + d_{k+1} - \delta_k).

Where that bound falls below the margin the segment is bisected (the midpoint evaluated, up to
``max_depth`` times), so a contact between samples is not missed. The same bound with
:math:`\delta` summed over several samples lets most of a plan be checked at every
``stride``-th sample only: a stretch between two of them is evaluated sample by sample only where
its bound does not clear the margin (near the body); far from it (most of a plan) one sample in
``stride`` is evaluated. Pairs closer than the margin at the path's *start* (the robot is where it
is) must not come more than ``start_slack`` closer than they start, on the samples.

Not checked: the arm against itself (the hand folded onto its own upper arm) and the fingers'
motion during a plan (they are taken where they are at the plan's start). The model is not
thread-safe (one Pinocchio data per model), as :class:`~lfd_ros.core.kinematics.Kinematics`.

References
----------
.. [1] J. Carpentier et al., "The Pinocchio C++ library", IEEE/SICE SII, 2019 (collision and
   distance computation with coal / hpp-fcl).
"""

from __future__ import annotations

import logging
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from lfd_ros.core.errors import KinematicsError

_LOG = logging.getLogger(__name__)

#: pairs closer than this at the home configuration are in contact by construction (m)
HOME_CONTACT = 1e-3


class Contact(NamedTuple):
    """The closest approach of a path: links ``link_a`` (the arm's) and ``link_b``, at sample
    ``sample`` (time ``t`` s), ``distance`` m apart (negative: penetrating), below ``threshold``
    (the margin, or the pair's distance at the start less the slack)."""

    link_a: str
    link_b: str
    sample: int
    t: float
    distance: float
    threshold: float
    #: the pair's distance at the path's start when it started within the margin, else None
    at_start: float | None = None

    def describe(self) -> str:
        what = (f'{-self.distance * 1000:.1f} mm into each other' if self.distance < 0 else
                f'{self.distance * 1000:.1f} mm apart')
        where = f'{self.link_a} and {self.link_b} come {what} at t = {self.t:.2f} s (sample ' \
                f'{self.sample}), '
        if self.at_start is not None:
            return where + (f'closer than the {self.at_start * 1000:.1f} mm they start at, '
                            'already within the self-collision margin')
        return where + f'within the self-collision margin {self.threshold * 1000:.1f} mm'



@dataclass(frozen=True)
class PathDistance:
    """Per-sample minimum distance (m) of a path and its closest pair; ``evaluations`` counts the
    configurations evaluated (samples and bisection points)."""

    distance: np.ndarray
    pair: tuple[str, str]
    sample: int
    evaluations: int


class SelfCollision:
    """Distances between one arm (``joints``) and the rest of a robot's collision geometry.

    Build with :func:`from_urdf` or :func:`from_mjcf`. ``joint_names`` is the order of the full
    configurations passed in (:attr:`Kinematics.joint_names`); ``q_home`` (that order) is the
    robot's home, where pairs in contact are excluded.

    Raises:
        KinematicsError: arm joints the model lacks, or no pair left to check.
    """

    def __init__(self, model: pin.Model, geom: pin.GeometryModel, *,
                 joint_names: Sequence[str], joints: Sequence[str], q_home: Any,
                 home_contact: float = HOME_CONTACT, source: str = '') -> None:
        self.model = model
        self.source = source
        self.joints = list(joints)
        missing = [j for j in self.joints if not model.existJointName(j)]
        if missing:
            msg = f'self-collision model ({source}) lacks the arm joints {missing}'
            raise KinematicsError(msg)
        self._data = model.createData()
        # full configuration (caller's order) -> Pinocchio q
        self._to_pin = np.array([model.idx_qs[model.getJointId(n)] if model.existJointName(n)
                                 and model.joints[model.getJointId(n)].nq == 1 else -1
                                 for n in joint_names], dtype=int)
        self._names = list(joint_names)
        arm_ids = [model.getJointId(j) for j in self.joints]
        root = min(arm_ids, key=lambda j: len(model.supports[j]))
        subtree = {int(j) for j in model.subtrees[root]}
        self._arm_q = np.array([model.idx_qs[j] for j in arm_ids], dtype=int)
        objs = list(geom.geometryObjects)
        arm = [i for i, o in enumerate(objs) if o.parentJoint in subtree]
        rest = [i for i, o in enumerate(objs) if o.parentJoint not in subtree]
        self._links = [model.frames[o.parentFrame].name for o in objs]
        pairs = [(a, b) for a in arm for b in rest
                 if not _adjacent(model, objs[a].parentJoint, objs[b].parentJoint)]
        home = self._pin_q(np.asarray(q_home, dtype=float))
        probe = pin.GeometryModel()
        for o in objs:
            probe.addGeometryObject(o)
        for a, b in pairs:
            probe.addCollisionPair(pin.CollisionPair(a, b))
        d_home = _all_distances(model, self._data, probe, home)
        #: pairs left out because they touch at home (link names)
        self.excluded_at_home = [(self._links[a], self._links[b])
                                 for (a, b), d in zip(pairs, d_home, strict=True)
                                 if d < home_contact]
        keep = [p for p, d in zip(pairs, d_home, strict=True) if d >= home_contact]
        if not keep:
            msg = f'self-collision model ({source}): no pair of the arm and the body to check'
            raise KinematicsError(msg)
        geom.removeAllCollisionPairs()
        for a, b in keep:
            geom.addCollisionPair(pin.CollisionPair(a, b))
        self.geom = geom
        self._gdata = pin.GeometryData(geom)
        self._pairs = keep
        self._radius = _joint_radii(model, geom, arm_ids, arm)

    # ------------------------------------------------------------------ queries
    @property
    def n_pairs(self) -> int:
        return len(self._pairs)

    def _pin_q(self, q_full: np.ndarray) -> np.ndarray:
        if q_full.shape != (len(self._names),):
            msg = f'q has shape {q_full.shape}, the model has {len(self._names)} joints'
            raise KinematicsError(msg)
        q: np.ndarray = np.array(pin.neutral(self.model), dtype=float)
        ok = self._to_pin >= 0
        q[self._to_pin[ok]] = q_full[ok]
        return q

    def distance(self, q_full: Any) -> tuple[float, str, str]:
        """The smallest distance (m, negative: penetration) of the arm to the body at the full
        configuration ``q_full`` and the two links."""
        q = self._pin_q(np.asarray(q_full, dtype=float))
        return self._min(q)

    def _min(self, q: np.ndarray) -> tuple[float, str, str]:
        k = int(pin.computeDistances(self.model, self._data, self.geom, self._gdata, q))
        a, b = self._pairs[k]
        return float(self._gdata.distanceResults[k].min_distance), self._links[a], self._links[b]

    def pair_distances(self, q_full: Any) -> dict[tuple[str, str], float]:
        """Every checked pair's distance (m) at ``q_full`` (the closest geometries per link
        pair)."""
        q = self._pin_q(np.asarray(q_full, dtype=float))
        pin.computeDistances(self.model, self._data, self.geom, self._gdata, q)
        out: dict[tuple[str, str], float] = {}
        for k, (a, b) in enumerate(self._pairs):
            key = (self._links[a], self._links[b])
            d = float(self._gdata.distanceResults[k].min_distance)
            out[key] = min(d, out.get(key, np.inf))
        return out

    def check_path(self, q_arm: Any, *, q_start: Any, t: Any, margin: float,
                   start_slack: float = 2e-3, max_depth: int = 6,
                   stride: int = 8) -> Contact | None:
        """The first sample of the arm path ``q_arm`` (n, len(joints); the other joints at the
        full configuration ``q_start``) closer than ``margin`` (m), or None when the path is clear
        (module docstring: every ``stride``-th sample, the samples between them where the bound
        over the stretch is below the margin, bisected where the bound between two samples is;
        pairs closer than the margin at the start may not come ``start_slack`` closer, checked at
        every sample).

        Raises:
            KinematicsError: a path or start of the wrong size.
        """
        path = np.asarray(q_arm, dtype=float)
        tt = np.asarray(t, dtype=float)
        if path.ndim != 2 or path.shape[1] != len(self.joints) or path.shape[0] != tt.shape[0]:
            msg = f"path {path.shape} and times {tt.shape} do not fit the arm's " \
                  f'{len(self.joints)} joints'
            raise KinematicsError(msg)
        base = self._pin_q(np.asarray(q_start, dtype=float))
        # pairs already within the margin at the start: checked on their own
        near = self._near_pairs(base, margin)
        for k in near:
            self._gdata.deactivateCollisionPair(k)
        try:
            hit = self._check_main(path, base, tt, margin, max_depth, stride)
        finally:
            for k in near:
                self._gdata.activateCollisionPair(k)
        if hit is None and near:
            hit = self._check_near(path, base, tt, near, start_slack)
        return hit

    def _near_pairs(self, base: np.ndarray, margin: float) -> dict[int, float]:
        pin.computeDistances(self.model, self._data, self.geom, self._gdata, base)
        return {k: float(r.min_distance) for k, r in enumerate(self._gdata.distanceResults)
                if r.min_distance < margin}

    def _check_main(self, path: np.ndarray, base: np.ndarray, t: np.ndarray, margin: float,
                    max_depth: int, stride: int) -> Contact | None:
        """Every ``stride``-th sample, and every sample of a stretch between two of them whose
        bound (the arm's motion summed over the stretch) does not clear the margin; between
        two samples whose bound does not, the segment is bisected."""
        q = base.copy()
        n = path.shape[0]
        dist = np.full(n, np.nan)
        pairs: list[tuple[str, str]] = [('', '')] * n

        def at(k: int) -> float:
            if np.isnan(dist[k]):
                q[self._arm_q] = path[k]
                d, a, b = self._min(q)
                dist[k], pairs[k] = d, (a, b)
            return float(dist[k])

        def contact(k: int) -> Contact:
            return Contact(pairs[k][0], pairs[k][1], k, float(t[k]), float(dist[k]), margin)

        if at(0) < margin:
            return contact(0)
        delta = np.abs(np.diff(path, axis=0)) @ self._radius
        cum = np.concatenate([[0.0], np.cumsum(delta)])
        coarse = [*range(0, n, max(1, stride))]
        if coarse[-1] != n - 1:
            coarse.append(n - 1)
        for a, b in zip(coarse[:-1], coarse[1:], strict=True):
            if at(b) >= margin and 0.5 * (dist[a] + dist[b] - (cum[b] - cum[a])) >= margin:
                continue
            for k in range(a + 1, b + 1):
                if at(k) < margin:
                    return contact(k)
                if 0.5 * (dist[k - 1] + dist[k] - delta[k - 1]) >= margin:
                    continue
                hit = self._bisect(path[k - 1], path[k], float(dist[k - 1]), float(dist[k]),
                                   float(delta[k - 1]), base, margin, max_depth)
                if hit is not None:
                    return Contact(hit[1], hit[2], k - 1, float(t[k - 1]), hit[0], margin)
        return None

    def _bisect(self, qa: np.ndarray, qb: np.ndarray, da: float, db: float, delta: float,
                base: np.ndarray, margin: float, depth: int) -> tuple[float, str, str] | None:
        """A configuration on the segment ``qa``..``qb`` closer than ``margin``, or None."""
        if 0.5 * (da + db - delta) >= margin or depth <= 0:
            return None
        q = base.copy()
        mid = 0.5 * (qa + qb)
        q[self._arm_q] = mid
        d, a, b = self._min(q)
        if d < margin:
            return d, a, b
        half = 0.5 * delta
        return (self._bisect(qa, mid, da, d, half, base, margin, depth - 1)
                or self._bisect(mid, qb, d, db, half, base, margin, depth - 1))

    def _check_near(self, path: np.ndarray, base: np.ndarray, t: np.ndarray,
                    near: dict[int, float], slack: float) -> Contact | None:
        for k in range(len(self._pairs)):
            if k not in near:
                self._gdata.deactivateCollisionPair(k)
        try:
            q = base.copy()
            for s in range(path.shape[0]):
                q[self._arm_q] = path[s]
                pin.computeDistances(self.model, self._data, self.geom, self._gdata, q)
                for k, d0 in near.items():
                    d = float(self._gdata.distanceResults[k].min_distance)
                    if d < d0 - slack:
                        a, b = self._pairs[k]
                        return Contact(self._links[a], self._links[b], s, float(t[s]), d,
                                       d0 - slack, d0)
        finally:
            for k in range(len(self._pairs)):
                self._gdata.activateCollisionPair(k)
        return None


# ---------------------------------------------------------------------- building
def from_urdf(urdf: str, *, joint_names: Sequence[str], joints: Sequence[str], q_home: Any,
              package_dirs: Sequence[str] | None = None) -> SelfCollision | None:
    """The self-collision model of a URDF (text) and its ``<collision>`` elements; None (logged)
    when it has none or its meshes cannot be read. ``package://NAME/`` mesh paths are looked up in
    ``package_dirs`` (default: the ROS ``share`` folders of ``AMENT_PREFIX_PATH`` and the
    directories holding an importable Python package ``NAME``)."""
    if '<collision' not in urdf:
        _LOG.warning('self-collision: the URDF has no <collision> geometry; plans are not '
                     'checked for self-collision')
        return None
    dirs = list(package_dirs) if package_dirs is not None else _package_dirs(urdf)
    try:
        model = pin.buildModelFromXML(urdf)
        geom = pin.buildGeomFromUrdfString(model, urdf, pin.COLLISION, package_dirs=dirs)
    except Exception as err:  # pinocchio raises RuntimeError / ValueError (a mesh not found)
        _LOG.warning("self-collision: cannot read the URDF's collision geometry (%s); plans are "
                     'not checked for self-collision', err)
        return None
    return _build(model, geom, joint_names=joint_names, joints=joints, q_home=q_home,
                  source='URDF <collision>')


def from_mjcf(path_or_xml: str, *, joint_names: Sequence[str], joints: Sequence[str],
              q_home: Any) -> SelfCollision | None:
    """The self-collision model of an MJCF (a path, or text whose mesh directory is absolute)
    from its geoms; None (logged) when it has none or they cannot be read."""
    text = str(path_or_xml)
    tmp = None
    if text.lstrip().startswith('<'):
        fd, tmp = tempfile.mkstemp(suffix='.xml', prefix='lfd_selfcol_')
        with os.fdopen(fd, 'w') as f:
            f.write(text)
        path = tmp
    else:
        path = text
    try:
        full = pin.buildModelFromMJCF(path)
        geom = pin.buildGeomFromMJCF(full, path, pin.COLLISION)
    except Exception as err:  # pinocchio raises RuntimeError / ValueError
        _LOG.warning("self-collision: cannot read the MJCF's collision geometry (%s); plans are "
                     'not checked for self-collision', err)
        return None
    finally:
        if tmp is not None:
            os.unlink(tmp)
    free = [j for j in range(1, full.njoints) if full.joints[j].nq == 7]
    if free:
        full, geom = pin.buildReducedModel(full, geom, free, pin.neutral(full))
    return _build(full, geom, joint_names=joint_names, joints=joints, q_home=q_home,
                  source='MJCF geoms')


def _build(model: pin.Model, geom: pin.GeometryModel, *, joint_names: Sequence[str],
           joints: Sequence[str], q_home: Any, source: str) -> SelfCollision | None:
    if geom.ngeoms == 0:
        _LOG.warning('self-collision: the model (%s) has no collision geometry; plans are not '
                     'checked for self-collision', source)
        return None
    for obj in geom.geometryObjects:
        if isinstance(obj.geometry, coal.BVHModelBase):   # a mesh: its convex hull
            obj.geometry = _hull(obj.geometry)
    return SelfCollision(model, geom, joint_names=joint_names, joints=joints, q_home=q_home,
                         source=source)


def _hull(mesh: Any) -> Any:
    """The convex hull of a mesh (qhull, with its triangles and vertex neighbours, which GJK's
    hill-climbing support function and EPA need: ``BVHModel.buildConvexRepresentation`` gave
    penetration depths that changed from call to call, -11 to -25 mm for one configuration
    where this hull and MuJoCo both give -24.8 mm)."""
    points = coal.StdVec_Vec3s()
    for p in np.asarray(mesh.vertices(), dtype=float):
        points.append(p)
    return coal.Convex.convexHull(points, True, 'Qt')


def _package_dirs(urdf: str) -> list[str]:
    """Folders holding the ``package://NAME`` of a URDF: ROS share folders and Python packages."""
    import importlib.util
    dirs: list[str] = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(os.path.join(prefix, 'share'))
    for name in sorted(set(re.findall(r'package://([^/"\s]+)/', urdf))):
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.submodule_search_locations:
            for loc in spec.submodule_search_locations:
                dirs.append(os.path.dirname(os.path.abspath(loc)))
    return [d for d in dict.fromkeys(dirs) if os.path.isdir(d)]


def _adjacent(model: pin.Model, ja: int, jb: int) -> bool:
    """Whether the links of joints ``ja`` and ``jb`` are parent and child (or one body)."""
    return ja == jb or int(model.parents[ja]) == jb or int(model.parents[jb]) == ja


def _all_distances(model: pin.Model, data: Any, geom: pin.GeometryModel,
                   q: np.ndarray) -> list[float]:
    gdata = pin.GeometryData(geom)
    pin.computeDistances(model, data, geom, gdata, q)
    return [float(r.min_distance) for r in gdata.distanceResults]


def _joint_radii(model: pin.Model, geom: pin.GeometryModel, arm_ids: Sequence[int],
                 arm_geoms: Sequence[int]) -> np.ndarray:
    """:math:`r_j` of the module docstring for each arm joint: the farthest any geometry it
    moves can be from its origin (segment lengths plus bounding spheres)."""
    objs = list(geom.geometryObjects)
    radius = np.zeros(len(arm_ids))
    for i, j in enumerate(arm_ids):
        if 'Prismatic' in model.joints[j].shortname() or \
                model.joints[j].shortname().startswith('JointModelP'):
            radius[i] = 1.0
            continue
        best = 0.0
        for g in arm_geoms:
            obj = objs[g]
            chain = [int(x) for x in model.supports[obj.parentJoint]]
            if j not in chain:
                continue
            below = chain[chain.index(j) + 1:]
            seg = sum(float(np.linalg.norm(model.jointPlacements[x].translation)) for x in below)
            obj.geometry.computeLocalAABB()
            centre = obj.placement.act(np.asarray(obj.geometry.aabb_center, dtype=float))
            best = max(best, seg + float(np.linalg.norm(centre)) + obj.geometry.aabb_radius)
        radius[i] = best
    return radius
