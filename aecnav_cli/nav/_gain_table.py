"""G(f) from a table of viewpoints, so that the explorer's rays follow what changed.

Each viewpoint's fan (`_frontier_kernels.cast_fan`, the rays of `path_gains_fast`) is cast once,
and the distinct unknown cells it sees are kept as a list of flat cell indices in a pool, keyed by
the viewpoint (row, col, heading). G(f), the size of the union of its viewpoints' lists, is then the
count a fresh cast of all of them gives.

An entry stays while nothing it read can have changed (`GainTable.expire`). Explored cells stay
explored, so apart from the cells that were explored and changed their obstacle state (the maps'
``reblock_log``), a change can only turn unknown cells into explored ones: an entry is dropped when
one of its listed cells is no longer unknown, or when a cell that flipped lies in its fan within its
rays' reach. (A slot probe never runs forever: live and dropped entries together fill at most 5/8
of the slots before the table is compacted.)

Summing the lists of a long path is itself the cost once the casts are few (a path 20 m long has 27
viewpoints that each see hundreds of unknown cells), so each frontier also keeps a *record*: the
union of the lists of its viewpoints far from the agent (its tail, which stays put while the agent
moves: `viewpoint_anchor="frontier"`), filed under the slot of its last viewpoint. While every
member of a record is still in the table unchanged and among the frontier's viewpoints, G is the
record's cells plus the new cells of the other viewpoints' lists.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from aecnav_cli.nav._explore_cache import changes_since
from aecnav_cli.nav._frontier_kernels import cast_fan

G_TABLE_SLOTS = 1 << 16
"""Viewpoints the table has slots for (a power of two; kept under 5/8 full)."""
G_TABLE_CELLS = 1 << 23
"""Unknown cells (int32 indices, 32 MB) the table can hold over all its viewpoints' lists."""
G_RECORD_CELLS = 1 << 21
"""Cells (int32, 8 MB) the frontiers' records can hold over all of them."""
G_RECORDS = 1 << 13
"""Frontier records the table can hold."""
MIN_TAIL = 3
"""A frontier with fewer viewpoints far from the agent gets no record."""

# per-slot int64 columns of GainTable.slot
STATE, BOX_R0, BOX_R1, BOX_C0, BOX_C1, FIRST, LENGTH, GEN, RECORD, MARK, STOP, LIST_R0, LIST_R1, LIST_C0, LIST_C1 = range(15)
N_SLOT_COLUMNS = 15
# BOX_*: the square every ray sample of the entry lies in; LIST_*: the box of its listed cells (empty: 0, 0, 0, 0)
EMPTY, LIVE, DROPPED = 0, 1, 2
# counters
TOP, USED, CASTS, HITS, N_REC, MEM_TOP, REC_TOP, REC_HITS, TAG, EPOCH, N_LIVE = range(11)
N_COUNTERS = 11


@nb.njit(cache=True, nogil=True)
def _slot_of(keys, slot, r, c, hd):
    """(slot holding the viewpoint or -1, the slot to insert it at)."""
    mask = slot.shape[0] - 1
    i = ((r * 1000003 + c) * 1000003 + int(hd * 1e6)) & mask
    free = -1
    while slot[i, STATE] != EMPTY:
        if slot[i, STATE] == LIVE:
            if keys[i, 0] == r and keys[i, 1] == c and keys[i, 2] == hd:
                return i, -1
        elif free < 0:
            free = i
        i = (i + 1) & mask
    return -1, (i if free < 0 else free)


@nb.njit(cache=True, nogil=True)
def _forget_records(slot, counters):
    """Drop every frontier record (the entries stay)."""
    if counters[N_REC] != 0:  # else none is filed: every slot's RECORD is -1 already
        slot[:, RECORD] = -1
    counters[N_REC] = 0
    counters[MEM_TOP] = 0
    counters[REC_TOP] = 0


@nb.njit(cache=True, nogil=True)
def _forget_all(slot, counters):
    """Drop every entry and record; a new epoch (slots resolved before it are stale)."""
    if counters[USED] != 0:  # else every slot is EMPTY already (USED counts the slots not EMPTY)
        slot[:, STATE] = EMPTY
    counters[EPOCH] += 1
    counters[TOP] = 0
    counters[USED] = 0
    counters[N_LIVE] = 0
    _forget_records(slot, counters)


@nb.njit(cache=True, nogil=True)
def _compact(keys, slot, pool, counters, live_list):
    """Drop the dropped entries and close the pool's gaps (the records go: slots move); when the live
    entries would still fill a quarter of the slots or half the pool, forget everything instead."""
    live = np.flatnonzero(slot[:, STATE] == LIVE)
    total = 0
    for i in live:
        total += slot[i, LENGTH]
    if live.shape[0] > slot.shape[0] // 4 or total > pool.shape[0] // 2:
        _forget_all(slot, counters)
        return
    k_keys = keys[live].copy()
    k_slot = slot[live].copy()
    k_pool = np.empty(total, pool.dtype)
    o = 0
    for n in range(live.shape[0]):
        i = live[n]
        k_pool[o:o + slot[i, LENGTH]] = pool[slot[i, FIRST]:slot[i, FIRST] + slot[i, LENGTH]]
        o += slot[i, LENGTH]
    slot[:, STATE] = EMPTY
    pool[:total] = k_pool
    o = 0
    for n in range(live.shape[0]):
        _, s = _slot_of(keys, slot, int(k_keys[n, 0]), int(k_keys[n, 1]), k_keys[n, 2])
        keys[s] = k_keys[n]
        slot[s] = k_slot[n]
        slot[s, FIRST] = o
        o += k_slot[n, LENGTH]
        live_list[n] = s
    counters[N_LIVE] = live.shape[0]
    counters[TOP] = total
    counters[USED] = live.shape[0]
    counters[EPOCH] += 1
    _forget_records(slot, counters)


@nb.njit(cache=True, nogil=True)
def _list_box(pool, first, top, w, slot, s):
    """Write the half-open box of the flat cells ``pool[first:top]`` (a map ``w`` wide) to slot s's LIST_*."""
    r0 = c0 = np.int64(1) << 62
    r1 = c1 = np.int64(0)
    for j in range(first, top):
        r = pool[j] // w
        c = pool[j] - r * w
        r0, r1, c0, c1 = min(r0, r), max(r1, r + 1), min(c0, c), max(c1, c + 1)
    if top == first:
        r0 = r1 = c0 = c1 = 0
    slot[s, LIST_R0], slot[s, LIST_R1], slot[s, LIST_C0], slot[s, LIST_C1] = r0, r1, c0, c1


@nb.njit(cache=True, nogil=True)
def _resolve(explored, obstacles, r0f, c0f, hd, n_rays, start, step_rad, n_steps, reach, vstamp, vid0, keys, slot, pool, counters,
             live_list):
    """The slot of one viewpoint, cast and filed when the table does not hold it. Returns (slot,
    vstamp ids used)."""
    r, c = int(r0f), int(c0f)
    s, free = _slot_of(keys, slot, r, c, hd)
    if s >= 0:
        counters[HITS] += 1
        return s, 0
    if counters[USED] + 1 > (slot.shape[0] * 5) // 8:
        _compact(keys, slot, pool, counters, live_list)
        _, free = _slot_of(keys, slot, r, c, hd)
    used = 1
    top, far = cast_fan(explored, obstacles, r0f, c0f, hd, n_rays, start, step_rad, n_steps, vstamp, vid0, pool, counters[TOP])
    if top < 0:  # the pool is full: close its gaps (or start afresh) and cast again
        _compact(keys, slot, pool, counters, live_list)
        _, free = _slot_of(keys, slot, r, c, hd)
        used += 1
        top, far = cast_fan(explored, obstacles, r0f, c0f, hd, n_rays, start, step_rad, n_steps, vstamp, vid0 + 1, pool, counters[TOP])
        if top < 0:  # an empty pool holds any one fan's list (GainTable sizes it so)
            _forget_all(slot, counters)
            _, free = _slot_of(keys, slot, r, c, hd)
            used += 1
            top, far = cast_fan(explored, obstacles, r0f, c0f, hd, n_rays, start, step_rad, n_steps, vstamp, vid0 + 2, pool, 0)
    s = free
    if slot[s, STATE] == EMPTY:
        counters[USED] += 1
    keys[s, 0] = r
    keys[s, 1] = c
    keys[s, 2] = hd
    slot[s, STATE] = LIVE
    live_list[counters[N_LIVE]] = s  # a free slot is never listed: entries leave the list as they are dropped
    counters[N_LIVE] += 1
    slot[s, BOX_R0] = r - reach
    slot[s, BOX_R1] = r + reach + 1
    slot[s, BOX_C0] = c - reach
    slot[s, BOX_C1] = c + reach + 1
    slot[s, FIRST] = counters[TOP]
    slot[s, LENGTH] = top - counters[TOP]
    _list_box(pool, counters[TOP], top, explored.shape[1], slot, s)
    slot[s, GEN] += 1
    slot[s, RECORD] = -1
    slot[s, STOP] = int(math.ceil(far)) + 1
    counters[TOP] = top
    counters[CASTS] += 1
    return s, used


@nb.njit(cache=True, nogil=True)
def _add_lists(slots, a, b, slot, pool, stamp, sid, skip1, skip2):
    """Stamp ``sid`` on the cells of the lists of viewpoints a..b (their slots in ``slots``) whose mark
    is neither skip1 nor skip2; returns how many were not stamped yet."""
    count = 0
    for v in range(a, b):
        s = slots[v]
        if slot[s, MARK] == skip1 or slot[s, MARK] == skip2:
            continue
        for j in range(slot[s, FIRST], slot[s, FIRST] + slot[s, LENGTH]):
            if stamp[pool[j]] != sid:
                stamp[pool[j]] = sid
                count += 1
    return count


@nb.njit(cache=True, nogil=True)
def _count_direct(explored, obstacles, vps, a, b, n_rays, start, step_rad, n_steps, vstamp, vid0, stamp, sid):
    """The distinct unknown cells the fans of viewpoints a..b see, cast without the table. Returns
    (the count, vstamp ids used)."""
    scratch = np.empty(n_rays * n_steps, np.int32)  # a fan never lists more cells than it has samples
    count = 0
    for v in range(a, b):
        top, _ = cast_fan(explored, obstacles, vps[v, 0], vps[v, 1], vps[v, 2], n_rays, start, step_rad, n_steps,
                           vstamp, vid0 + v - a, scratch, 0)
        for j in range(top):
            if stamp[scratch[j]] != sid:
                stamp[scratch[j]] = sid
                count += 1
    return count, b - a


@nb.njit(cache=True, nogil=True)
def viewpoint_gains(explored, obstacles, vps, v_off, agent_rc, tail_cells, half_fov_rad, step_rad, range_cells, reach,
                    stamp, stamp_id0, vstamp, vstamp_id0, keys, slot, pool, rec, members, rec_cells, counters, live_list):
    """G(f) of frontier i from the viewpoints ``vps[v_off[i]:v_off[i + 1]]`` ((V, 3) float, row, col,
    heading), the last one its end. agent_rc: (2,) int; a viewpoint farther than ``tail_cells``
    (Chebyshev) from it is in the frontier's tail. stamp, vstamp: flat int32 scratch the size of the
    map; frontier i counts under stamp id ``stamp_id0 + i``, casts dedup under fresh vstamp ids from
    ``vstamp_id0`` (no clearing). reach: the half-side (cells) of the box a viewpoint's rays can read.
    rec: (R, 4) int64 records (first member, members, first cell, cells); members: (M, 2) int64
    (slot, generation); rec_cells: int32 pool; live_list: (S,) int64, the live slots (the first
    ``counters[N_LIVE]``). Returns (G (F,) int64, vstamp ids used)."""
    n_rays = int(math.floor(2.0 * half_fov_rad / step_rad + 1e-6)) + 1
    start = -0.5 * (n_rays - 1) * step_rad
    n_steps = int(range_cells * 2.0) + 1
    n_f = v_off.shape[0] - 1
    out = np.zeros(n_f, np.int64)
    vid = vstamp_id0
    slots = np.empty(vps.shape[0], np.int64)
    full = False  # the record cells ran out: the next record to be filed starts them afresh
    for f in range(n_f):
        a, b = v_off[f], v_off[f + 1]
        if a == b:
            continue
        # a compaction while resolving moves (or forgets) the slots resolved before it: resolve again
        for _ in range(3):
            epoch = counters[EPOCH]
            for v in range(a, b):
                s, used = _resolve(explored, obstacles, vps[v, 0], vps[v, 1], vps[v, 2], n_rays, start, step_rad, n_steps, reach,
                                   vstamp, vid, keys, slot, pool, counters, live_list)
                slots[v] = s
                vid += used
            if counters[EPOCH] == epoch:
                break
        else:  # one frontier's lists do not fit the table: count them without it
            out[f], used = _count_direct(explored, obstacles, vps, a, b, n_rays, start, step_rad, n_steps, vstamp, vid,
                                         stamp, stamp_id0 + f)
            vid += used
            continue
        sid = stamp_id0 + f
        count = 0
        end = slots[b - 1]
        rid = slot[end, RECORD]
        counters[TAG] += 2
        tag = counters[TAG]  # tag: a member of the record; tag + 1: a member seen among the viewpoints
        ok = rid >= 0
        if ok:
            m0, nm = rec[rid, 0], rec[rid, 1]
            for m in range(m0, m0 + nm):
                s = members[m, 0]
                if slot[s, STATE] != LIVE or slot[s, GEN] != members[m, 1]:
                    ok = False
                    break
                slot[s, MARK] = tag
        if ok:
            seen = 0
            for v in range(a, b):
                if slot[slots[v], MARK] == tag:
                    slot[slots[v], MARK] = tag + 1
                    seen += 1
            ok = seen == nm
        if not ok:
            counters[TAG] += 2  # the check may have left marks: fresh tags for the count below
            tag = counters[TAG]
        if ok:
            counters[REC_HITS] += 1
            c0, nc = rec[rid, 2], rec[rid, 3]
            for j in range(c0, c0 + nc):
                stamp[rec_cells[j]] = sid
            out[f] = nc + _add_lists(slots, a, b, slot, pool, stamp, sid, tag + 1, tag + 1)
            continue
        # no usable record: count every list, the tail's first, and file the tail's union as the record
        n_tail = 0
        for v in range(a, b):
            if max(abs(int(vps[v, 0]) - agent_rc[0]), abs(int(vps[v, 1]) - agent_rc[1])) > tail_cells and slot[slots[v], MARK] != tag:
                slot[slots[v], MARK] = tag
                n_tail += 1
        filing = n_tail >= MIN_TAIL
        if filing and (full or counters[N_REC] >= rec.shape[0] or counters[MEM_TOP] + n_tail > members.shape[0]):
            _forget_records(slot, counters)  # full: start the records afresh (they are rebuilt as frontiers are seen)
            full = False
        c_first = counters[REC_TOP]
        for v in range(a, b):
            s = slots[v]
            if slot[s, MARK] != tag:
                continue
            for j in range(slot[s, FIRST], slot[s, FIRST] + slot[s, LENGTH]):
                cell = pool[j]
                if stamp[cell] != sid:
                    stamp[cell] = sid
                    if filing:
                        if c_first + count >= rec_cells.shape[0]:
                            filing, full = False, True
                        else:
                            rec_cells[c_first + count] = cell
                    count += 1
        if filing:
            rid = counters[N_REC]
            rec[rid, 0], rec[rid, 1], rec[rid, 2], rec[rid, 3] = counters[MEM_TOP], n_tail, c_first, count
            m = counters[MEM_TOP]
            for v in range(a, b):
                s = slots[v]
                if slot[s, MARK] == tag:
                    slot[s, MARK] = tag + 1  # filed once
                    members[m, 0], members[m, 1] = s, slot[s, GEN]
                    m += 1
            counters[MEM_TOP] = m
            counters[REC_TOP] = c_first + count
            counters[N_REC] += 1
            slot[end, RECORD] = rid
        out[f] = count + _add_lists(slots, a, b, slot, pool, stamp, sid, tag, tag + 1)
    return out, vid - vstamp_id0


@nb.njit(cache=True, nogil=True)
def _meets(slot, i, changed, col=BOX_R0):
    """Whether entry i's box (the four columns from ``col``: BOX_R0, its ray square, or LIST_R0, its
    listed cells) meets one of ``changed`` ((B, 4) int64 half-open r0, r1, c0, c1)."""
    r0, r1, c0, c1 = slot[i, col], slot[i, col + 1], slot[i, col + 2], slot[i, col + 3]
    for b in range(changed.shape[0]):
        if changed[b, 0] < r1 and r0 < changed[b, 1] and changed[b, 2] < c1 and c0 < changed[b, 3]:
            return True
    return False


@nb.njit(cache=True, nogil=True)
def _keep(slot, live_list, n, i):
    """Write slot i back at position n of the live list if it is still live; returns the next position."""
    if slot[i, STATE] == LIVE:
        live_list[n] = i
        return n + 1
    return n


@nb.njit(cache=True, nogil=True)
def expire_viewpoints(slot, changed, live_list, counters):
    """Drop the live entries whose box meets one of ``changed`` ((B, 4) int64 half-open r0, r1, c0, c1).
    The expiries walk the live list (`viewpoint_gains`), not every slot, and close it over the entries
    they drop."""
    n = 0
    for q in range(counters[N_LIVE]):
        i = live_list[q]
        if _meets(slot, i, changed):
            slot[i, STATE] = DROPPED
        n = _keep(slot, live_list, n, i)
    counters[N_LIVE] = n


@nb.njit(cache=True, nogil=True)
def _samples_one(keys, slot, i, cells, half_span):
    """Whether entry i's rays can have sampled one of ``cells`` (`expire_near_cells`)."""
    orr = keys[i, 0] + 0.5
    occ = keys[i, 1] + 0.5
    for k in range(cells.shape[0]):
        r, c = cells[k, 0], cells[k, 1]
        if not (slot[i, BOX_R0] <= r < slot[i, BOX_R1] and slot[i, BOX_C0] <= c < slot[i, BOX_C1]):
            continue
        dr = r + 0.5 - orr
        dc = c + 0.5 - occ
        d = math.hypot(dr, dc)
        if d <= 1.5:
            return True
        if d - 0.7072 <= slot[i, STOP]:
            off = math.atan2(dr, dc) - keys[i, 2]
            off = (off + math.pi) % (2.0 * math.pi) - math.pi
            if abs(off) <= half_span + math.asin(min(1.0, 0.7072 / d)) + 1e-6:
                return True
    return False


@nb.njit(cache=True, nogil=True)
def expire_near_cells(keys, slot, cells, half_fov_rad, step_rad, live_list, counters):
    """Drop the live entries whose rays can have sampled one of ``cells`` ((K, 2) int64): the cell's
    square lies within the fan (the ray angles, widened by the angle the square spans from the
    viewpoint) and no farther than the farthest sample of the entry's cast. A superset of the
    entries that read the cell."""
    n_rays = int(math.floor(2.0 * half_fov_rad / step_rad + 1e-6)) + 1
    half_span = 0.5 * (n_rays - 1) * step_rad
    box = np.empty((1, 4), np.int64)  # the cells' box: an entry whose ray square misses it samples none of them
    box[0, 0], box[0, 1] = cells[:, 0].min(), cells[:, 0].max() + 1
    box[0, 2], box[0, 3] = cells[:, 1].min(), cells[:, 1].max() + 1
    n = 0
    for q in range(counters[N_LIVE]):
        i = live_list[q]
        if _meets(slot, i, box) and _samples_one(keys, slot, i, cells, half_span):
            slot[i, STATE] = DROPPED
        n = _keep(slot, live_list, n, i)
    counters[N_LIVE] = n


@nb.njit(cache=True, nogil=True)
def verify_viewpoints(slot, pool, explored, obstacles, changed, live_list, counters):
    """Drop the live entries whose listed cells' box meets one of ``changed`` ((B, 4) int64) and one of
    whose listed cells is now explored or an obstacle (explored, obstacles: flat bool maps). Exact
    where the cells the entry's rays pass that were explored at its cast kept their obstacle state
    (`expire_viewpoints` drops the entries near a cell that did not): a listed cell was unknown and
    free then, so it is the only kind of cell that can change what the rays see."""
    n = 0
    for q in range(counters[N_LIVE]):
        i = live_list[q]
        if _meets(slot, i, changed, LIST_R0):  # a listed cell outside every changed box is as it was
            for j in range(slot[i, FIRST], slot[i, FIRST] + slot[i, LENGTH]):
                if explored[pool[j]] or obstacles[pool[j]]:
                    slot[i, STATE] = DROPPED
                    break
        n = _keep(slot, live_list, n, i)
    counters[N_LIVE] = n


class GainTable:
    """G(f) of the explorer's frontiers from the viewpoint table (module docstring)."""

    def __init__(self, size_cells: int, slots: int = G_TABLE_SLOTS, cells: int = G_TABLE_CELLS,
                 records: int = G_RECORDS, record_cells: int = G_RECORD_CELLS) -> None:
        if slots < 16 or slots & (slots - 1):
            raise ValueError(f"slots must be a power of two of at least 16, not {slots}")
        self._keys = np.zeros((slots, 3), np.float64)
        self._slot = np.zeros((slots, N_SLOT_COLUMNS), np.int64)
        self._pool = np.zeros(cells, np.int32)
        self._rec = np.zeros((records, 4), np.int64)
        self._members = np.zeros((4 * records * 8, 2), np.int64)
        self._rec_cells = np.zeros(record_cells, np.int32)
        self._counters = np.zeros(N_COUNTERS, np.int64)
        self._live = np.zeros(slots, np.int64)  # the live slots, the first counters[N_LIVE]
        self._vstamp = np.zeros(size_cells * size_cells, np.int32)
        self._vstamp_id = 0
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        _forget_all(self._slot, self._counters)
        self._maps, self._version, self._rays = None, None, None
        self._last = None  # (viewpoints, offsets, G) of the last call

    @property
    def casts(self) -> int:
        """Viewpoint fans cast since the table was made."""
        return int(self._counters[CASTS])

    @property
    def record_hits(self) -> int:
        """Frontiers whose G came from their record since the table was made."""
        return int(self._counters[REC_HITS])

    def gains(self, maps, vps: np.ndarray, v_off: np.ndarray, agent_rc, cfg, cell_m: float, stamp: np.ndarray, next_stamp) -> np.ndarray:
        """(F,) int64 G of the frontiers owning ``vps[v_off[i]:v_off[i + 1]]`` ((V, 3) global).

        agent_rc: the agent's global cell; cfg: the ExploreConfig (ray settings); stamp, next_stamp:
        the explorer's scratch array and its id allocator (one id per frontier). Rays run on the
        whole map: beyond the crop is unknown.
        """
        rays = (math.radians(cfg.ray_fov_deg) / 2.0, math.radians(cfg.ray_step_deg), cfg.ray_range / cell_m)
        if rays != self._rays:
            self.reset()
            self._rays = rays
            fan = (int(math.floor(2.0 * rays[0] / rays[1] + 1e-6)) + 1) * (int(rays[2] * 2.0) + 1)
            if len(self._pool) < fan:  # an empty pool must hold any one fan's list
                self._pool = np.zeros(fan, np.int32)
        if not self.expire(maps) and self._last is not None and self._last[0] is vps and self._last[1] is v_off:
            return self._last[2].copy()  # the explorer's kept viewpoints, and no cell changed: the same G
        if self._vstamp_id + 10 * len(vps) + 1 >= np.iinfo(np.int32).max:  # three casts per viewpoint, three tries, one direct count
            self._vstamp.fill(0)
            self._vstamp_id = 0
        n_f = len(v_off) - 1
        reach = int(math.ceil(rays[2])) + 2  # every ray sample lies within this of its viewpoint
        gains, used = viewpoint_gains(
            maps.explored, maps.obstacles, vps, np.asarray(v_off, np.int64), np.asarray(agent_rc, np.int64), 2 * reach, *rays, reach,
            stamp.reshape(-1), next_stamp(n_f), self._vstamp, self._vstamp_id + 1,
            self._keys, self._slot, self._pool, self._rec, self._members, self._rec_cells, self._counters, self._live,
        )
        self._vstamp_id += int(used) + 1
        self._last = (vps, v_off, gains.copy())
        return gains

    def expire(self, maps) -> bool:
        """Drop the entries a change since the last call can have changed: those whose rays can reach a
        cell that was explored and changed its obstacle state (all near the changed box of a version
        that does not list those cells), and those listing a cell that is no longer unknown. Returns
        whether any explored or obstacle cell may have changed."""
        changed = changes_since(maps.change_log, self._version) if self._maps is maps else None
        log = maps.reblock_log
        if changed is None or not log or log[0][0] > self._version + 1:
            _forget_all(self._slot, self._counters)
            self._last = None
        else:
            # touch() appends to both logs, so their entries pair up version for version
            since = [(box, cells) for (v, box), (_, cells) in zip(maps.change_log, log) if v > self._version]
            listed = [cells for _, cells in since if cells is not None and len(cells)]
            coarse = [box for box, cells in since if cells is None and box]
            if coarse:
                expire_viewpoints(self._slot, np.asarray(coarse, np.int64).reshape(-1, 4), self._live, self._counters)
            if listed:
                expire_near_cells(self._keys, self._slot, np.concatenate(listed).astype(np.int64), self._rays[0], self._rays[1],
                                  self._live, self._counters)
            if changed:
                verify_viewpoints(self._slot, self._pool, maps.explored.reshape(-1), maps.obstacles.reshape(-1),
                                  np.asarray(changed, np.int64).reshape(-1, 4), self._live, self._counters)
        self._maps, self._version = maps, maps.version
        return changed != []
