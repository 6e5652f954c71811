"""FK/Jacobian code generation for a serial chain.

Each joint axis has been rotated onto its local z, so every joint motion is ``Rz(q)`` or
``Tz(q)`` between constant transforms. The chain is multiplied out symbolically (polynomials in
``q_i``, ``cos q_i``, ``sin q_i`` with float coefficients, zero and one entries folded away) and
emitted as straight-line Python: the same source runs on floats (``math``, one configuration) and
on numpy columns (``N`` configurations at once, no Python loop over ``N``).
"""

import math

import numpy as np

__all__ = ['compile_chain']


class _Gen:
    """Straight-line code emitter; expressions are dicts {monomial (tuple of names): coef}."""

    def __init__(self):
        self.lines = []
        self.count = 0

    @staticmethod
    def const(c):
        return {(): float(c)} if c != 0.0 else {}

    @staticmethod
    def var(name):
        return {(name,): 1.0}

    @staticmethod
    def add(*polys):
        out = {}
        for p in polys:
            for k, v in p.items():
                out[k] = out.get(k, 0.0) + v
        return {k: v for k, v in out.items() if v != 0.0}

    @staticmethod
    def scale(p, c):
        c = float(c)
        return {k: v * c for k, v in p.items()} if c != 0.0 else {}

    @staticmethod
    def mul(a, b):
        out = {}
        for ka, va in a.items():
            for kb, vb in b.items():
                k = tuple(sorted(ka + kb))
                out[k] = out.get(k, 0.0) + va * vb
        return {k: v for k, v in out.items() if v != 0.0}

    @staticmethod
    def expr(p):
        if not p:
            return '0.0'
        terms = []
        for mono, c in p.items():
            c = float(c)
            if not mono:
                terms.append(repr(c))
                continue
            prod = '*'.join(mono)
            if c == 1.0:
                terms.append(prod)
            elif c == -1.0:
                terms.append('-' + prod)
            else:
                terms.append(f'{c!r}*{prod}')
        s = ' + '.join(terms).replace('+ -', '- ')
        return s

    def mat(self, p):
        """Materialize p into a temporary unless it is 0, a constant or +-one variable."""
        if len(p) == 0:
            return p
        if len(p) == 1:
            (mono, c), = p.items()
            if not mono or (len(mono) == 1 and abs(c) == 1.0):
                return p
        name = f't{self.count}'
        self.count += 1
        self.lines.append(f'{name} = {self.expr(p)}')
        return self.var(name)

    def times_const(self, M, F):
        """M (3x4 symbolic, homogeneous) @ F (4x4 constant)."""
        out = [[None] * 4 for _ in range(3)]
        for r in range(3):
            for c in range(4):
                terms = [self.scale(M[r][j], F[j, c]) for j in range(3)]
                if c == 3:
                    terms.append(M[r][3])
                out[r][c] = self.mat(self.add(*terms))
        return out


def _generate(pres, types, post, tool):
    """Generate the body of FK/Jacobian code; returns (lines, T, frames, J) symbolic."""
    g = _Gen()
    n = len(types)
    M = [[g.const(v) for v in row] for row in np.eye(4)[:3]]
    frames, axes, origins = [], [], []
    for i in range(n):
        M = g.times_const(M, pres[i])
        if types[i] == 'prismatic':
            qi = g.var(f'q{i}')
            for r in range(3):
                M[r][3] = g.mat(g.add(M[r][3], g.mul(qi, M[r][2])))
        else:
            g.lines.append(f'c{i} = cos(q{i})')
            g.lines.append(f's{i} = sin(q{i})')
            C, S = g.var(f'c{i}'), g.var(f's{i}')
            for r in range(3):
                x, y = M[r][0], M[r][1]
                M[r][0] = g.mat(g.add(g.mul(C, x), g.mul(S, y)))
                M[r][1] = g.mat(g.add(g.mul(C, y), g.scale(g.mul(S, x), -1.0)))
        axes.append([M[r][2] for r in range(3)])
        origins.append([M[r][3] for r in range(3)])
        frames.append((M, post[i]))
    T = g.times_const(M, tool)
    g.n_fk_lines = len(g.lines)
    pe = [T[r][3] for r in range(3)]
    J = [[None] * n for _ in range(6)]
    for i in range(n):
        z = axes[i]
        if types[i] == 'prismatic':
            for r in range(3):
                J[r][i] = z[r]
                J[r + 3][i] = {}
            continue
        d = [g.mat(g.add(pe[r], g.scale(origins[i][r], -1.0))) for r in range(3)]
        cr = [g.add(g.mul(z[1], d[2]), g.scale(g.mul(z[2], d[1]), -1.0)),
              g.add(g.mul(z[2], d[0]), g.scale(g.mul(z[0], d[2]), -1.0)),
              g.add(g.mul(z[0], d[1]), g.scale(g.mul(z[1], d[0]), -1.0))]
        for r in range(3):
            J[r][i] = cr[r]
            J[r + 3][i] = z[r]
    return g, T, frames, J



def compile_chain(pres, types, post, tool):
    """Build the scalar and batch FK / FK+Jacobian / frames functions of a chain.

    ``pres[i]``: constant 4x4 transform before joint i (its axis along the local z), ``types[i]``
    ``'revolute'`` or ``'prismatic'``, ``post[i]``: constant transform from the joint frame to the
    reported link frame, ``tool``: constant transform after the last joint. Returns the scalar
    namespace (``fk``, ``fkj``, ``frames``), the batch namespace (``fk_b``, ``fkj_b``,
    ``frames_b``) and the generated source.
    """
    n = len(types)
    g, T, frames, J = _generate(pres, types, post, tool)
    body = g.lines
    body_fk = g.lines[:g.n_fk_lines]
    ex = _Gen.expr
    t_entries = [ex(T[r][c]) for r in range(3) for c in range(4)]
    j_entries = [ex(J[r][i]) for r in range(6) for i in range(n)]
    # frames: each link frame = canonical frame @ post (constant), computed after the body
    g2 = _Gen()
    g2.count = g.count
    frame_entries = []
    for M, P in frames:
        F = g2.times_const(M, P)
        frame_entries.append([ex(F[r][c]) for r in range(3) for c in range(4)])
    qs = ', '.join(f'q{i}' for i in range(n)) + (',' if n == 1 else '')
    src = []
    ind = '    '
    tail16 = ['0.0', '0.0', '0.0', '1.0']
    # scalar
    src.append('def fk(q):')
    src.append(f'{ind}{qs} = q')
    src += [ind + s for s in body_fk]
    src.append(f'{ind}return ({", ".join(t_entries + tail16)})')
    src.append('def fkj(q):')
    src.append(f'{ind}{qs} = q')
    src += [ind + s for s in body]
    src.append(f'{ind}return ({", ".join(t_entries + tail16 + j_entries)})')
    src.append('def frames(q):')
    src.append(f'{ind}{qs} = q')
    src += [ind + s for s in body_fk + g2.lines]
    allf = []
    for fe in frame_entries:
        allf += fe + tail16
    src.append(f'{ind}return ({", ".join(allf + t_entries + tail16)},)')
    # batch
    for name, what in (('fk_b', 'T'), ('fkj_b', 'TJ'), ('frames_b', 'F')):
        args = {'T': 'Q, T', 'TJ': 'Q, T, J', 'F': 'Q, F'}[what]
        src.append(f'def {name}({args}):')
        src.append(f'{ind}{qs} = ascontiguousarray(Q.T)')
        src += [ind + s for s in (body if what == 'TJ' else body_fk)]
        if what == 'F':
            src += [ind + s for s in g2.lines]
            for k, fe in enumerate(frame_entries + [t_entries]):
                for e, v in enumerate(fe):
                    src.append(f'{ind}F[:, {k}, {e // 4}, {e % 4}] = {v}')
            continue
        for e, v in enumerate(t_entries):
            src.append(f'{ind}T[:, {e // 4}, {e % 4}] = {v}')
        if what == 'TJ':
            for e, v in enumerate(j_entries):
                src.append(f'{ind}J[:, {e // n}, {e % n}] = {v}')
    code = '\n'.join(src) + '\n'
    scalar_ns = {'cos': math.cos, 'sin': math.sin}
    batch_ns = {'cos': np.cos, 'sin': np.sin, 'ascontiguousarray': np.ascontiguousarray}
    exec(compile(code, '<kinematics-generated>', 'exec'), scalar_ns)  # noqa: S102
    exec(compile(code, '<kinematics-generated>', 'exec'), batch_ns)  # noqa: S102
    return scalar_ns, batch_ns, code

