"""_numba"""
