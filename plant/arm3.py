"""Closed-form dynamics of the 3-link planar arm in relative joint coordinates.

An independent derivation (textbook Lagrangian in relative angles, Coriolis terms
from the Christoffel symbols of ``dM/dq``) used to cross-check the general n-link
model of :mod:`plant.arm`. Same conventions: uniform slender links, gravity
along ``-y``.
"""

from __future__ import annotations

import math
from typing import Sequence

__all__ = ["Arm3"]


class Arm3:
    """Three-link planar arm with closed-form ``M``, ``h`` and ``g``."""

    def __init__(self, l: Sequence[float], m: Sequence[float], g0: float):
        if len(l) != 3 or len(m) != 3:
            raise ValueError("Arm3 needs exactly 3 lengths and 3 masses")
        self.l1, self.l2, self.l3 = (float(x) for x in l)
        self.m1, self.m2, self.m3 = (float(x) for x in m)
        self.g0 = float(g0)
        self.c1, self.c2, self.c3 = self.l1 / 2, self.l2 / 2, self.l3 / 2
        self.I1 = self.m1 * self.l1 ** 2 / 12
        self.I2 = self.m2 * self.l2 ** 2 / 12
        self.I3 = self.m3 * self.l3 ** 2 / 12

    def mass_matrix(self, q):
        l1, l2 = self.l1, self.l2
        lc1, lc2, lc3 = self.c1, self.c2, self.c3
        m1, m2, m3 = self.m1, self.m2, self.m3
        I1, I2, I3 = self.I1, self.I2, self.I3
        c2, c3, c23 = math.cos(q[1]), math.cos(q[2]), math.cos(q[1] + q[2])
        M11 = (I1 + I2 + I3 + m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2 + 2 * l1 * lc2 * c2)
               + m3 * (l1 ** 2 + l2 ** 2 + lc3 ** 2 + 2 * l1 * l2 * c2 + 2 * l1 * lc3 * c23
                       + 2 * l2 * lc3 * c3))
        M12 = (I2 + I3 + m2 * (lc2 ** 2 + l1 * lc2 * c2)
               + m3 * (l2 ** 2 + lc3 ** 2 + l1 * l2 * c2 + l1 * lc3 * c23 + 2 * l2 * lc3 * c3))
        M13 = I3 + m3 * (lc3 ** 2 + l1 * lc3 * c23 + l2 * lc3 * c3)
        M22 = I2 + I3 + m2 * lc2 ** 2 + m3 * (l2 ** 2 + lc3 ** 2 + 2 * l2 * lc3 * c3)
        M23 = I3 + m3 * (lc3 ** 2 + l2 * lc3 * c3)
        M33 = I3 + m3 * lc3 ** 2
        return [[M11, M12, M13], [M12, M22, M23], [M13, M23, M33]]

    def _dM(self, q):
        """``[dM/dq1, dM/dq2, dM/dq3]`` (M does not depend on q1)."""
        l1, l2 = self.l1, self.l2
        lc2, lc3 = self.c2, self.c3
        m2, m3 = self.m2, self.m3
        s2, s3, s23 = math.sin(q[1]), math.sin(q[2]), math.sin(q[1] + q[2])
        d2_11 = -2 * m2 * l1 * lc2 * s2 - m3 * (2 * l1 * l2 * s2 + 2 * l1 * lc3 * s23)
        d2_12 = -m2 * l1 * lc2 * s2 - m3 * (l1 * l2 * s2 + l1 * lc3 * s23)
        d2_13 = -m3 * l1 * lc3 * s23
        d3_11 = -m3 * (2 * l1 * lc3 * s23 + 2 * l2 * lc3 * s3)
        d3_12 = -m3 * (l1 * lc3 * s23 + 2 * l2 * lc3 * s3)
        d3_13 = -m3 * (l1 * lc3 * s23 + l2 * lc3 * s3)
        d3_22 = -2 * m3 * l2 * lc3 * s3
        d3_23 = -m3 * l2 * lc3 * s3
        zero = [[0.0] * 3 for _ in range(3)]
        dq2 = [[d2_11, d2_12, d2_13], [d2_12, 0.0, 0.0], [d2_13, 0.0, 0.0]]
        dq3 = [[d3_11, d3_12, d3_13], [d3_12, d3_22, d3_23], [d3_13, d3_23, 0.0]]
        return [zero, dq2, dq3]

    def coriolis(self, q, qd):
        """``h_i = sum_jk c_ijk qd_j qd_k`` with ``c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)/2``."""
        dM = self._dM(q)
        h = [0.0, 0.0, 0.0]
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    cijk = 0.5 * (dM[k][i][j] + dM[j][i][k] - dM[i][j][k])
                    h[i] += cijk * qd[j] * qd[k]
        return h

    def gravity(self, q):
        g0 = self.g0
        l1, l2 = self.l1, self.l2
        lc1, lc2, lc3 = self.c1, self.c2, self.c3
        m1, m2, m3 = self.m1, self.m2, self.m3
        c1 = math.cos(q[0])
        c12 = math.cos(q[0] + q[1])
        c123 = math.cos(q[0] + q[1] + q[2])
        g3 = g0 * m3 * lc3 * c123
        g2 = g0 * (m2 * lc2 + m3 * l2) * c12 + g3
        g1 = g0 * (m1 * lc1 + (m2 + m3) * l1) * c1 + g2
        return [g1, g2, g3]
