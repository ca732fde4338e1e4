"""The stick-slip engine: Taichi kernels and their launchers. Arrays in, arrays out."""
