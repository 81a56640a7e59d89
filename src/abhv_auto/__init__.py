"""abhv_auto: AUTO-07p-style continuation over a bundled C kernel.

The ABHV (air-breathing hypersonic vehicle) longitudinal model is the first
user; the kernel is generic and takes any AUTO-style C equations file.
"""
__version__ = "0.1.0"
