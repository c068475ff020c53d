"""Meshed objects: contacts on a closed triangle mesh (trimesh).

One idea per module:

``repair``
    Is the mesh an object? :func:`validate_mesh` (closed, manifold, oriented
    outward), :func:`repair_mesh` (seams, duplicate and zero-area faces,
    winding), :func:`one_body` (manifold3d union of overlapping bodies, one of
    several disjoint ones).
``crossings``
    Where the surface crosses itself: :func:`self_intersections`,
    :func:`crossing_segments`, :func:`winding_number`, :func:`star_certificate`.
``triangles``
    Point–triangle geometry: :func:`closest_on_triangles`.
``boundary``
    :func:`boundary_max`: a local maximum along the boundary of one face's
    piece (triangle ∩ disc), the fast path of the smooth-normal polish.
``surface``
    :class:`MeshSurface`: closest points, face and smooth (Phong) normals,
    sharp edges and singular vertices, ρ^U, regions.
``region``
    :class:`MeshRegion`: the connected clipped region R_i (eq. (11)), its
    chart for the paper's NLP and its drawing; its other concerns are parts of it:
``sampling``
    Points spread over the region (``RegionSampling``).
``bounds``
    Upper bounds of ζ_i per face, to order and prune the faces (``FaceBounds``).
``placement``
    The exact best placement for a fixed twist (``FacePlacement``).
``load``
    The one mesh path, :func:`load_object_mesh` (grasp files and ``batch``; its settings a
    :class:`MeshLoadOptions`), and a grasp
    file's ``object: {mesh: PATH, ...}``: :func:`load_mesh_object`,
    :func:`parse_mesh_surface`, :data:`LENGTH_UNITS`.

Every public name of these modules is importable from here.
"""

from __future__ import annotations

from .crossings import (SELF_INTERSECTION_TOL, crossing_segments, self_intersections,
                        star_certificate, winding_number)
from .repair import (DEGENERATE_AREA_REL, MAX_SLIVER_REPAIRS, NEEDLE_RATIO, Topology,
                     edge_use_counts, mesh_topology, one_body, repair_mesh, repair_with_topology,
                     validate_mesh)
from .boundary import BoundaryMax, boundary_max
from .triangles import closest_on_triangles, point_segment_distance
from .region import (FACE_NUDGE, PIN_LIMIT, SMOOTH_BOUND_SPLIT, SMOOTH_POLISH_FTOL,
                     SMOOTH_POLISH_ITER, MeshRegion)
from .surface import (CENTROID_TREE_MIN_FACES, NORMAL_MODES, SHARP_ANGLE_DEG, SNAP_TOLERANCE_REL,
                      VERTEX_DEFECT_DEG, MeshSurface, corner_angles)
from .load import (LENGTH_UNITS, LoadedMesh, MeshLoadOptions, crossing_note, load_mesh_object,
                   load_object_mesh, parse_mesh_surface, read_mesh, unique_rows_first)

__all__ = ["MeshSurface", "MeshRegion", "load_mesh_object", "parse_mesh_surface", "LENGTH_UNITS",
           "NORMAL_MODES", "SHARP_ANGLE_DEG", "VERTEX_DEFECT_DEG", "SNAP_TOLERANCE_REL",
           "DEGENERATE_AREA_REL", "FACE_NUDGE", "SMOOTH_POLISH_ITER", "SMOOTH_POLISH_FTOL",
           "PIN_LIMIT", "MAX_SLIVER_REPAIRS", "NEEDLE_RATIO", "SELF_INTERSECTION_TOL",
           "validate_mesh", "repair_mesh", "one_body", "self_intersections", "star_certificate", "edge_use_counts",
           "closest_on_triangles", "point_segment_distance", "boundary_max", "BoundaryMax",
           "SMOOTH_BOUND_SPLIT", "Topology", "mesh_topology", "repair_with_topology",
           "CENTROID_TREE_MIN_FACES", "corner_angles", "read_mesh", "unique_rows_first",
           "load_object_mesh", "LoadedMesh", "MeshLoadOptions", "crossing_note", "crossing_segments", "winding_number"]
