"""The simulation endpoint of UNO Push (PyBullet)."""

from unopush.blas_kernels import pin_blas_kernels

pin_blas_kernels()  # before PyBullet or numpy load: unopush/blas_kernels.py
