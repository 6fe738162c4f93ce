//! Exact NURBS constructors of the shell reference surfaces.
