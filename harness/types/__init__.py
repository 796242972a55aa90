"""The data types at the bottom of the layering (numpy/scipy only, no I/O): what the file formats return and the
trajectory maths works on."""
