"""The measurement kinds, one module each (validation.post.measurement.Measurement;
registered by defining the class): the depth profile, the simple shear's bulk values, the
split-bottom field. A new kind is one new module here, imported below (the registry's
order: the index, the tidy table and the messages take the kinds in it), and the processing
it names; none of the places that use the registry changes."""
from validation.post.measurements import profile, bulk, field  # noqa: F401  (registers them, in this order)
