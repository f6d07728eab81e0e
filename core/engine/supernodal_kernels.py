"""Compiled kernels of the supernodal Cholesky factor (core.engine.supernodal): the ordering,
the symbolic analysis, the multifrontal numeric factorisation and the back-substitutions.

Every kernel releases the GIL. Import through core.engine.jit.kernels("engine.supernodal_kernels").

Conventions: a matrix pattern is given by columns (indptr, indices); after the ordering the
matrix is P A P^T and "column j" means column j of the permuted matrix. Supernode s holds the
consecutive columns first[s] .. first[s + 1] - 1, which share one row structure
rows[rp[s] : rp[s + 1]] (sorted; its first entries are the supernode's own columns); its block of
L is stored by rows, its lower trapezoid only (row i from lx[lp[s] + _row_start(i, c_s)]), at
lx[lp[s] : lp[s + 1]].
"""
import numba
import numpy as np
from numba.typed import List

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)
_jit_fast = numba.njit(cache=cache_enabled(), nogil=True, fastmath=True)

#: parts of at most this many vertices are not dissected further. Measured: dissecting down to
#: single vertices gives the fastest solves; larger leaves in their given order, or ordered by
#: minimum degree (less fill), give more and smaller supernodes, whose overhead costs more than
#: the fill saved (90k triangles: 7.2 ms against 7.9-9.2 ms per solve)
LEAF = 1
#: columns per panel of the dense partial factorisation of a front
PANEL = 32


@_jit
def _bfs_levels(sub, indptr, indices, mark, stamp, start, level, queue):
    """Breadth-first levels from `start` inside the part (vertices v with mark[v] == stamp);
    level[v] = -1 for the part's vertices it does not reach. Returns the last vertex reached."""
    for v in sub:
        level[v] = -1
    level[start] = 0
    queue[0] = start
    head, tail = 0, 1
    while head < tail:
        v = queue[head]
        head += 1
        for p in range(indptr[v], indptr[v + 1]):
            u = indices[p]
            if mark[u] == stamp and level[u] < 0:
                level[u] = level[v] + 1
                queue[tail] = u
                tail += 1
    return queue[tail - 1]


@_jit
def _split_between_ties(key, order):
    """Where to halve the sorted part: the position nearest the middle, within its middle fifth,
    where the key changes (vertices on one layer of a regular grid stay on one side), else the
    middle."""
    m = len(order)
    half = m // 2
    for off in range(m // 10 + 1):
        for i in (half - off, half + off):
            if 0 < i < m and key[order[i - 1]] < key[order[i]]:
                return i
    return half


@_jit
def nested_dissection(indptr, indices, coords, leaf):
    """A fill-reducing ordering perm (perm[new] = old) of the symmetric pattern (indptr, indices)
    by nested dissection: each part is split in two halves, the vertices of the smaller side that
    touch the other half form the separator, which is ordered after both halves.

    The halves: by the coordinate of the longest extent of the part when coords (n, d) are given
    (d > 0), else by breadth-first level from a pseudo-peripheral vertex (the separator is then
    about one level set)."""
    n = len(indptr) - 1
    d = coords.shape[1]
    verts = np.arange(n)
    mark = np.full(n, -1, np.int64)
    level = np.zeros(n, np.int64)
    queue = np.empty(n, np.int64)
    tmp = np.empty(n, np.int64)
    is_sep = np.zeros(n, np.bool_)
    stack = np.empty((2 * n + 2, 2), np.int64)
    stack[0, 0], stack[0, 1] = 0, n
    top, stamp = 1, 0
    while top > 0:
        top -= 1
        lo, hi = stack[top, 0], stack[top, 1]
        m = hi - lo
        if m <= leaf:
            continue
        sub = verts[lo:hi]
        key = np.empty(m)
        if d > 0:
            axis, extent = 0, -1.0
            for k in range(d):
                mn, mx = np.inf, -np.inf
                for v in sub:
                    mn = min(mn, coords[v, k])
                    mx = max(mx, coords[v, k])
                if mx - mn > extent:
                    axis, extent = k, mx - mn
            for i in range(m):
                key[i] = coords[sub[i], axis]
        else:
            for v in sub:
                mark[v] = stamp
            far = _bfs_levels(sub, indptr, indices, mark, stamp, sub[0], level, queue)
            _bfs_levels(sub, indptr, indices, mark, stamp, far, level, queue)
            for i in range(m):
                lv = level[sub[i]]
                key[i] = lv if lv >= 0 else n + 1.0  # other components: after the reached one
            stamp += 1
        order = np.argsort(key, kind="mergesort")
        for i in range(m):
            tmp[i] = sub[order[i]]
        half = _split_between_ties(key, order)
        mark_a, mark_b = stamp, stamp + 1
        stamp += 2
        for i in range(m):
            mark[tmp[i]] = mark_a if i < half else mark_b
        n_a, n_b = 0, 0
        for i in range(m):
            v = tmp[i]
            other = mark_b if i < half else mark_a
            for p in range(indptr[v], indptr[v + 1]):
                if mark[indices[p]] == other:
                    is_sep[v] = True
                    break
            if is_sep[v]:
                if i < half:
                    n_a += 1
                else:
                    n_b += 1
        sep_in_a = n_a <= n_b
        w, a_end = lo, lo
        for i in range(m):  # the first half, then the second, without the separator
            if i == half:
                a_end = w
            v = tmp[i]
            if not (is_sep[v] and (i < half) == sep_in_a):
                verts[w] = v
                w += 1
        b_end = w
        for i in range(m):  # the separator last
            v = tmp[i]
            if is_sep[v] and (i < half) == sep_in_a:
                verts[w] = v
                w += 1
            is_sep[v] = False
        stack[top, 0], stack[top, 1] = lo, a_end
        stack[top + 1, 0], stack[top + 1, 1] = a_end, b_end
        top += 2
    return verts


@_jit
def permute_symmetric(indptr, indices, data, perm):
    """P A P^T by columns (indptr, indices, data; rows unsorted) for perm[new] = old."""
    n = len(indptr) - 1
    inverse = np.empty(n, np.int64)
    for i in range(n):
        inverse[perm[i]] = i
    ptr = np.zeros(n + 1, np.int64)
    for j in range(n):
        ptr[inverse[j] + 1] = indptr[j + 1] - indptr[j]
    for j in range(n):
        ptr[j + 1] += ptr[j]
    idx = np.empty(ptr[n], np.int64)
    val = np.empty(ptr[n])
    for new in range(n):
        old = perm[new]
        w = ptr[new]
        for p in range(indptr[old], indptr[old + 1]):
            idx[w] = inverse[indices[p]]
            val[w] = data[p]
            w += 1
    return ptr, idx, val


@_jit
def elimination_tree(n, ptr, idx, with_counts):
    """Parent of every column in the elimination tree (-1: a root) and, if with_counts, the
    number of off-diagonal entries of every column of L, from the symmetric pattern by columns
    (entries above the diagonal used; row subtrees, O(nnz(L)))."""
    parent = np.full(n, -1, np.int64)
    ancestor = np.full(n, -1, np.int64)
    for k in range(n):
        for p in range(ptr[k], ptr[k + 1]):
            i = idx[p]
            while i != -1 and i < k:  # path compression towards k
                nxt = ancestor[i]
                ancestor[i] = k
                if nxt == -1:
                    parent[i] = k
                i = nxt
    counts = np.zeros(n, np.int64)
    if not with_counts:
        return parent, counts
    mark = np.full(n, -1, np.int64)
    for k in range(n):
        mark[k] = k
        for p in range(ptr[k], ptr[k + 1]):
            i = idx[p]
            while i < k and mark[i] != k:  # row k of L: the path from i up to k
                counts[i] += 1
                mark[i] = k
                i = parent[i]
    return parent, counts


@_jit
def postorder(parent):
    """A postorder of the forest (children before parents, every subtree contiguous)."""
    n = len(parent)
    head = np.full(n, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    for j in range(n - 1, -1, -1):
        if parent[j] != -1:
            nxt[j] = head[parent[j]]
            head[parent[j]] = j
    post = np.empty(n, np.int64)
    stack = np.empty(n, np.int64)
    k = 0
    for r in range(n):
        if parent[r] != -1:
            continue
        top = 0
        stack[0] = r
        while top >= 0:
            v = stack[top]
            c = head[v]
            if c == -1:
                top -= 1
                post[k] = v
                k += 1
            else:
                head[v] = nxt[c]
                top += 1
                stack[top] = c
    return post


@_jit
def fundamental_supernodes(parent, counts):
    """first[s]: the first column of each supernode (and n at the end). Column j + 1 joins j's
    supernode when it is j's parent, j is its only child and their structures nest exactly."""
    n = len(parent)
    children = np.zeros(n, np.int64)
    for j in range(n):
        if parent[j] != -1:
            children[parent[j]] += 1
    first = np.empty(n + 1, np.int64)
    ns = 0
    for j in range(n):
        if j == 0 or not (parent[j - 1] == j and counts[j - 1] == counts[j] + 1 and children[j] == 1):
            first[ns] = j
            ns += 1
    first[ns] = n
    return first[: ns + 1].copy()


#: relaxed supernodes (CHOLMOD's default thresholds): a merge of up to RELAX_COLUMNS[i] columns is
#: allowed with a share of explicit zeros below RELAX_ZEROS[i] (1: always), beyond the last count
#: below RELAX_ZEROS[-1]. Measured against milder settings (fewer zeros, more supernodes): the
#: same solve speed within noise, the fastest factor.
RELAX_COLUMNS = np.array([4, 16, 48])
RELAX_ZEROS = np.array([1.0, 0.8, 0.1, 0.05])


@_jit
def relaxed_supernodes(first, parent, counts, relax_columns, relax_zeros):
    """Amalgamate supernodes (first, from fundamental_supernodes) with their last child where
    that stores few explicit zeros (relax_columns / relax_zeros: see RELAX_COLUMNS). Fewer, larger
    dense blocks: fewer row indices and longer inner loops in the factor and the solves.
    Returns (first, sizes): the new first columns and each supernode's number of rows."""
    ns = len(first) - 1
    start = np.empty(ns, np.int64)
    cols = np.empty(ns, np.int64)
    size = np.empty(ns, np.int64)
    kept = np.ones(ns, np.bool_)
    for s in range(ns):
        f = first[s]
        c = first[s + 1] - f
        m = counts[f] + 1
        start[s], cols[s], size[s] = f, c, m
        g = s - 1  # the group that ends just before s, if it is s's child
        if g >= 0 and parent[first[s] - 1] == f:
            mc = cols[g] + c
            mm = cols[g] + m
            zeros = mc * mm - (cols[g] * size[g] + c * m)
            frac = zeros / (mc * mm)
            limit = relax_zeros[len(relax_columns)]
            for i in range(len(relax_columns) - 1, -1, -1):
                if mc <= relax_columns[i]:
                    limit = relax_zeros[i]
            if frac < limit or limit >= 1.0:
                start[s], cols[s], size[s] = start[g], mc, mm
                kept[g] = False
    count = 0
    for s in range(ns):
        if kept[s]:
            count += 1
    out_first = np.empty(count + 1, np.int64)
    out_size = np.empty(count, np.int64)
    w = 0
    for s in range(ns):
        if kept[s]:
            out_first[w], out_size[w] = start[s], size[s]
            w += 1
    out_first[count] = first[ns]
    return out_first, out_size


@_jit
def supernode_structure(n, first, sizes, parent, ptr, idx):
    """Row structures of the supernodes (rp, rows: sorted; sizes[s] rows each) and their tree
    (children lists child_head / child_next, -1 terminated)."""
    ns = len(first) - 1
    snode_of = np.empty(n, np.int64)
    for s in range(ns):
        for j in range(first[s], first[s + 1]):
            snode_of[j] = s
    rp = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        rp[s + 1] = rp[s] + sizes[s]
    rows = np.empty(rp[ns], np.int64)
    child_head = np.full(ns, -1, np.int64)
    child_next = np.full(ns, -1, np.int64)
    for s in range(ns - 1, -1, -1):
        last = first[s + 1] - 1
        if parent[last] != -1:
            ps = snode_of[parent[last]]
            child_next[s] = child_head[ps]
            child_head[ps] = s
    mark = np.full(n, -1, np.int64)
    for s in range(ns):
        f, end = first[s], first[s + 1]
        w = rp[s]
        for j in range(f, end):
            rows[w] = j
            mark[j] = s
            w += 1
        for j in range(f, end):  # the matrix's own entries below the supernode
            for p in range(ptr[j], ptr[j + 1]):
                i = idx[p]
                if i >= end and mark[i] != s:
                    mark[i] = s
                    rows[w] = i
                    w += 1
        c = child_head[s]
        while c != -1:  # and the children's structures below it
            for q in range(rp[c] + first[c + 1] - first[c], rp[c + 1]):
                i = rows[q]
                if i >= end and mark[i] != s:
                    mark[i] = s
                    rows[w] = i
                    w += 1
            c = child_next[c]
        if w != rp[s + 1]:
            raise ValueError("supernode structure does not match its size")
        rows[rp[s] + end - f : w].sort()
    return rp, rows, child_head, child_next


@_jit_fast
def _partial_cholesky(ft, c):
    """Eliminate the first c columns of the dense front ft (stored ft[col, row], rows >= col
    used): afterwards ft[:c] holds the columns of L and ft[c:, c:] the update matrix
    F22 - L21 L21^T. Right-looking in panels of PANEL columns: a panel is factored, copied
    row-wise (q[i] = its row i), and the trailing front is updated by dot products of those rows,
    two columns by two rows at a time. False if a pivot is not positive."""
    m = ft.shape[0]
    q = np.empty((m, PANEL))
    for k0 in range(0, c, PANEL):
        k1 = min(k0 + PANEL, c)
        w = k1 - k0
        for k in range(k0, k1):
            dkk = ft[k, k]
            if not dkk > 0.0:
                return False
            dkk = np.sqrt(dkk)
            ft[k, k] = dkk
            rk = ft[k]
            inv = 1.0 / dkk
            for i in range(k + 1, m):
                rk[i] *= inv
            for j in range(k + 1, k1):
                v = rk[j]
                rj = ft[j]
                for i in range(j, m):
                    rj[i] -= rk[i] * v
        for kk in range(w):
            rk = ft[k0 + kk]
            for i in range(k1, m):
                q[i, kk] = rk[i]
        for j in range(k1, m):  # the diagonal of the trailing front
            qa = q[j, :w]
            t = 0.0
            for kk in range(w):
                t += qa[kk] * qa[kk]
            ft[j, j] -= t
        j = k1
        while j + 1 < m:  # below it, 2 columns x 2 rows per step: each loaded row used twice
            qa, qb = q[j, :w], q[j + 1, :w]
            ra, rb = ft[j], ft[j + 1]
            t = 0.0
            for kk in range(w):
                t += qb[kk] * qa[kk]
            ra[j + 1] -= t
            i = j + 2
            while i + 1 < m:
                qi, qk = q[i, :w], q[i + 1, :w]
                s00, s01, s10, s11 = 0.0, 0.0, 0.0, 0.0
                for kk in range(w):
                    x, y = qi[kk], qk[kk]
                    s00 += x * qa[kk]
                    s01 += x * qb[kk]
                    s10 += y * qa[kk]
                    s11 += y * qb[kk]
                ra[i] -= s00
                rb[i] -= s01
                ra[i + 1] -= s10
                rb[i + 1] -= s11
                i += 2
            if i < m:
                qi = q[i, :w]
                s00, s01 = 0.0, 0.0
                for kk in range(w):
                    s00 += qi[kk] * qa[kk]
                    s01 += qi[kk] * qb[kk]
                ra[i] -= s00
                rb[i] -= s01
            j += 2
    return True


@_jit
def _store_rows(ft, c, blk):
    """The front's first c columns of L (ft[k, i] = L[i, k]) into blk by rows, lower trapezoid
    only (see _row_start), in tiles of rows."""
    m = ft.shape[0]
    for i0 in range(0, m, 64):
        i1 = min(i0 + 64, m)
        for k in range(c):
            rk = ft[k]
            for i in range(max(i0, k), i1):
                blk[_row_start(i, c) + k] = rk[i]


@_jit
def _row_start(i, c):
    """Where row i of a supernode's block of c columns starts: rows i < c hold the i + 1 entries
    up to the diagonal, the rows below all c."""
    return i * (i + 1) // 2 if i < c else c * (c + 1) // 2 + (i - c) * c


@_jit
def supernode_parents(child_head, child_next):
    """The parent supernode of every supernode (-1: a root), from the children lists."""
    ns = len(child_head)
    parent = np.full(ns, -1, np.int64)
    for s in range(ns):
        c = child_head[s]
        while c != -1:
            parent[c] = s
            c = child_next[c]
    return parent


@_jit
def two_parts(sparent, work, max_top):
    """Split the supernode tree for two threads: (part_a, part_b, top), supernode ids in
    ascending (post)order. part_a and part_b are unions of whole subtrees with about equal
    work (no supernode of one is a descendant of the other's), top is the rest (their
    ancestors), processed after both. Found by moving the heaviest subtree root into top while
    it outweighs half of all remaining subtrees, at most max_top times; part_a is empty if no
    balanced split was found."""
    ns = len(sparent)
    sub = work.astype(np.float64)
    low = np.arange(ns)  # the lowest supernode of each subtree (postorder: a contiguous run)
    for s in range(ns):
        p = sparent[s]
        if p != -1:
            sub[p] += sub[s]
            low[p] = min(low[p], low[s])
    in_top = np.zeros(ns, np.bool_)
    frontier = np.zeros(ns, np.bool_)
    for s in range(ns):
        frontier[s] = sparent[s] == -1
    for _ in range(max_top):
        total, heavy, best = 0.0, -1, -1.0
        for s in range(ns):
            if frontier[s]:
                total += sub[s]
                if sub[s] > best:
                    heavy, best = s, sub[s]
        if heavy == -1 or best <= 0.5 * total:
            break
        frontier[heavy] = False
        in_top[heavy] = True
        for s in range(low[heavy], heavy):
            if sparent[s] == heavy:
                frontier[s] = True
    roots = np.flatnonzero(frontier)
    order = roots[np.argsort(-sub[roots])]
    group = np.zeros(ns, np.int64)
    load_a, load_b = 0.0, 0.0
    for x in order:  # heaviest first, to the lighter part
        g = 1 if load_a <= load_b else 2
        if g == 1:
            load_a += sub[x]
        else:
            load_b += sub[x]
        for s in range(low[x], x + 1):
            group[s] = g
    if max(load_a, load_b) > 0.65 * (load_a + load_b):
        return np.empty(0, np.int64), np.empty(0, np.int64), np.arange(ns)
    return np.flatnonzero(group == 1), np.flatnonzero(group == 2), np.flatnonzero(group == 0)


@_jit
def multifrontal_part(order, n, first, rp, rows, child_head, child_next, ptr, idx, val, lp, lx, carry, carry_at):
    """The multifrontal factorisation of the supernodes `order` (ascending) into lx (blocks at
    lp): each supernode's front gathers its columns of the matrix and its children's update
    matrices (extend-add), then eliminates its columns. A child done by an earlier call passes
    its front in carry[carry_at[child]]. Returns (bad, fronts, ids): bad = -1, or the first
    column whose pivot was not positive (the matrix is not positive definite); fronts / ids: the
    fronts whose update matrices no supernode of this call consumed (for a later call)."""
    ns = len(first) - 1
    pos = np.empty(n, np.int64)
    empty = np.zeros((0, 0))
    updates = List()
    for s in range(ns):
        updates.append(empty)
    for s in order:
        f = first[s]
        c = first[s + 1] - f
        m = rp[s + 1] - rp[s]
        r = rows[rp[s] : rp[s + 1]]
        for i in range(m):
            pos[r[i]] = i
        ft = np.zeros((m, m))
        for j in range(f, f + c):
            for p in range(ptr[j], ptr[j + 1]):
                if idx[p] >= j:
                    ft[j - f, pos[idx[p]]] += val[p]
        ch = child_head[s]
        while ch != -1:  # extend-add: the child's front below its own columns
            u = updates[ch] if carry_at[ch] < 0 else carry[carry_at[ch]]
            cc = first[ch + 1] - first[ch]
            below = rows[rp[ch] + cc : rp[ch + 1]]
            mu = len(below)
            at = np.empty(mu, np.int64)
            for a in range(mu):
                at[a] = pos[below[a]]
            for a in range(mu):
                fa = ft[at[a]]
                ua = u[cc + a]
                for b in range(a, mu):
                    fa[at[b]] += ua[cc + b]
            updates[ch] = empty
            ch = child_next[ch]
        if not _partial_cholesky(ft, c):
            return f, List([empty]), np.empty(0, np.int64)
        _store_rows(ft, c, lx[lp[s] : lp[s + 1]])
        if m > c:
            updates[s] = ft
    fronts = List([empty])
    fronts.pop()
    count = 0
    for s in order:
        if updates[s].shape[0] > 0:
            fronts.append(updates[s])
            count += 1
    ids = np.empty(count, np.int64)
    count = 0
    for s in order:
        if updates[s].shape[0] > 0:
            ids[count] = s
            count += 1
    return -1, fronts, ids


@_jit
def _supernode(s, first, rp, rows, lp, lx):
    """Supernode s: its first column f, c columns, m rows, row indices r, block blk, and where in
    blk the rows below its triangle start."""
    f = first[s]
    c = first[s + 1] - f
    return f, c, rp[s + 1] - rp[s], rows[rp[s] : rp[s + 1]], lx[lp[s] : lp[s + 1]], c * (c + 1) // 2


@_jit
def _column_buffers(order, first):
    """Three buffers as long as the widest supernode of `order` (one per right-hand side)."""
    widest = 1
    for s in order:
        widest = max(widest, first[s + 1] - first[s])
    return np.empty(widest), np.empty(widest), np.empty(widest)


@_jit
def _columns_out(x, f, c, t0, t1, t2):
    """t_q[k] = x[f + k, q] for the supernode's c unknowns (columns q < x.shape[1])."""
    k3 = x.shape[1]
    for k in range(c):
        t0[k] = x[f + k, 0]
        if k3 > 1:
            t1[k] = x[f + k, 1]
        if k3 > 2:
            t2[k] = x[f + k, 2]


@_jit
def _columns_in(x, f, c, t0, t1, t2):
    """x[f + k, q] = t_q[k]: the inverse of _columns_out."""
    k3 = x.shape[1]
    for k in range(c):
        x[f + k, 0] = t0[k]
        if k3 > 1:
            x[f + k, 1] = t1[k]
        if k3 > 2:
            x[f + k, 2] = t2[k]


def _make_passes(K):
    """The substitutions for groups of K right-hand-side columns (K a compile-time constant):
    forward and back over a list of supernodes, and the whole solve. x (G, n, K) holds the
    permuted unknowns of G groups (e.g. G frames of K coordinates).

    Per supernode and group, its unknowns are copied out by column (t0, t1, t2: contiguous),
    solved with its dense triangle, and each row of its block below costs one dot product with
    them (forward, scattered to the row's unknown) or one update of them (back, gathered). The
    groups take turns on each supernode, so its block is read from memory once for all of them."""

    @_jit_fast
    def forward(order, first, rp, rows, lp, lx, x, acc, owner, me):
        """L y = x for the supernodes `order` (ascending), in place. me >= 0: rows whose owner
        is not `me` (the ancestors' columns, shared with another thread) get their updates in
        acc instead of x."""
        t0, t1, t2 = _column_buffers(order, first)
        for s in order:
            f, c, m, r, blk, below = _supernode(s, first, rp, rows, lp, lx)
            for g in range(x.shape[0]):
                xg = x[g]
                ag = acc[g]
                if c == 1:  # one column (most supernodes at the leaves of the tree): no buffers
                    inv = 1.0 / blk[0]
                    y0 = xg[f, 0] * inv
                    y1 = xg[f, 1] * inv if K > 1 else 0.0
                    y2 = xg[f, 2] * inv if K > 2 else 0.0
                    xg[f, 0] = y0
                    if K > 1:
                        xg[f, 1] = y1
                    if K > 2:
                        xg[f, 2] = y2
                    for i in range(1, m):
                        li = blk[i]
                        ri = r[i]
                        y = xg if me < 0 or owner[ri] == me else ag
                        y[ri, 0] -= li * y0
                        if K > 1:
                            y[ri, 1] -= li * y1
                        if K > 2:
                            y[ri, 2] -= li * y2
                    continue
                _columns_out(xg, f, c, t0, t1, t2)
                for i in range(c):  # the dense triangle, by rows
                    start = i * (i + 1) // 2
                    lr = blk[start : start + i]
                    a0, a1, a2 = t0[i], 0.0, 0.0
                    if K > 1:
                        a1 = t1[i]
                    if K > 2:
                        a2 = t2[i]
                    for k in range(i):
                        li = lr[k]
                        a0 -= li * t0[k]
                        if K > 1:
                            a1 -= li * t1[k]
                        if K > 2:
                            a2 -= li * t2[k]
                    inv = 1.0 / blk[start + i]
                    t0[i] = a0 * inv
                    if K > 1:
                        t1[i] = a1 * inv
                    if K > 2:
                        t2[i] = a2 * inv
                for i in range(c, m):  # the rows below
                    lr = blk[below + (i - c) * c : below + (i - c + 1) * c]
                    a0, a1, a2 = 0.0, 0.0, 0.0
                    for k in range(c):
                        li = lr[k]
                        a0 += li * t0[k]
                        if K > 1:
                            a1 += li * t1[k]
                        if K > 2:
                            a2 += li * t2[k]
                    ri = r[i]
                    y = xg if me < 0 or owner[ri] == me else ag
                    y[ri, 0] -= a0
                    if K > 1:
                        y[ri, 1] -= a1
                    if K > 2:
                        y[ri, 2] -= a2
                _columns_in(xg, f, c, t0, t1, t2)

    @_jit_fast
    def back(order, first, rp, rows, lp, lx, x):
        """L^T z = x for the supernodes `order` (descending), in place."""
        t0, t1, t2 = _column_buffers(order, first)
        for s in order:
            f, c, m, r, blk, below = _supernode(s, first, rp, rows, lp, lx)
            for g in range(x.shape[0]):
                xg = x[g]
                if c == 1:
                    y0 = xg[f, 0]
                    y1 = xg[f, 1] if K > 1 else 0.0
                    y2 = xg[f, 2] if K > 2 else 0.0
                    for i in range(1, m):
                        li = blk[i]
                        ri = r[i]
                        y0 -= li * xg[ri, 0]
                        if K > 1:
                            y1 -= li * xg[ri, 1]
                        if K > 2:
                            y2 -= li * xg[ri, 2]
                    inv = 1.0 / blk[0]
                    xg[f, 0] = y0 * inv
                    if K > 1:
                        xg[f, 1] = y1 * inv
                    if K > 2:
                        xg[f, 2] = y2 * inv
                    continue
                _columns_out(xg, f, c, t0, t1, t2)
                for i in range(c, m):  # the rows below
                    lr = blk[below + (i - c) * c : below + (i - c + 1) * c]
                    ri = r[i]
                    y0 = xg[ri, 0]
                    y1 = xg[ri, 1] if K > 1 else 0.0
                    y2 = xg[ri, 2] if K > 2 else 0.0
                    for k in range(c):
                        li = lr[k]
                        t0[k] -= li * y0
                        if K > 1:
                            t1[k] -= li * y1
                        if K > 2:
                            t2[k] -= li * y2
                for i in range(c - 1, -1, -1):  # the dense triangle, transposed
                    start = i * (i + 1) // 2
                    lr = blk[start : start + i]
                    inv = 1.0 / blk[start + i]
                    y0 = t0[i] * inv
                    y1 = t1[i] * inv if K > 1 else 0.0
                    y2 = t2[i] * inv if K > 2 else 0.0
                    t0[i] = y0
                    if K > 1:
                        t1[i] = y1
                    if K > 2:
                        t2[i] = y2
                    for k in range(i):
                        li = lr[k]
                        t0[k] -= li * y0
                        if K > 1:
                            t1[k] -= li * y1
                        if K > 2:
                            t2[k] -= li * y2
                _columns_in(xg, f, c, t0, t1, t2)

    return forward, back


#: (forward, back) substitutions over a list of supernodes, for groups of 1, 2 and 3 columns (G
#: frames of a 1D, 2D or 3D problem).  No compiled solve calls them: numba hashes the closure
#: variables of a cached function into its cache key, and those of such a solve would be these
#: dispatchers, which hash differently in every process (it was compiled again each time, 1.1 s)
PASSES = {k: _make_passes(k) for k in (1, 2, 3)}
