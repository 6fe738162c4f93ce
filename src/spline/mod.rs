//! B-spline and NURBS bases and surfaces.
