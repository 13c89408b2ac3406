"""The C runtime's side of the toolchain: generated headers and the ctypes driver."""
