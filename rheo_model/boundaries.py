"""What the ends of a geometry's domain are (``boundaries`` of rheo_model.geometries): the
names a law's boundary conditions are chosen by (rheo_model.ngf's ``bc``). A leaf module,
so that the laws read them without importing the geometries, whose own solves import the
laws (SplitBottomCell.solve)."""

ROUGH_BASE = "rough base"
"""A fixed rough wall: the incline's base, the bottom of a finite bed under a plate."""
PLATE = "plate"
"""The rough plate that drives plane shear, at z = 0 of :class:`PlaneShearGravity`."""
FREE_SURFACE = "free surface"
"""The incline's surface z = h, where P = τ = 0."""
