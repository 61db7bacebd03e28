// A plain binary-heap A* (8-connected, octile heuristic) for benchmarks/astar_vs_cpp.py: the reference that
// planbench's compiled A* is measured against. Same move mask, same costs, same order (f, ties to the larger g,
// tolerance 1e-9), same stale-entry skip, so it expands the same nodes up to ties in both f and g.
//
// stdin (binary, little-endian): int64 w, h, queries, repeats; uint8 mask[w*h]; int64 sx sy gx gy per query.
// stdout: one line per query: "length expansions best_ns" (best of `repeats` runs, CPU time of this thread, so a
// loaded machine's preemption is not counted).
#include <algorithm>
#include <ctime>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <vector>

namespace {

const int DX[8] = {1, 1, 0, -1, -1, -1, 0, 1};
const int DY[8] = {0, 1, 1, 1, 0, -1, -1, -1};
const double SQRT2 = std::sqrt(2.0);
const double TIE_TOL = 1e-9;

struct Entry {
    double f, g;
    int64_t v;
};

struct After {  // std::push_heap keeps the largest on top: "a after b" in search order
    bool operator()(const Entry& a, const Entry& b) const {
        if (b.f < a.f - TIE_TOL) return true;
        return b.f <= a.f + TIE_TOL && b.g > a.g + TIE_TOL;
    }
};

double octile(int64_t x0, int64_t y0, int64_t x1, int64_t y1) {
    const double dx = (double)(x1 > x0 ? x1 - x0 : x0 - x1), dy = (double)(y1 > y0 ? y1 - y0 : y0 - y1);
    return dx + dy + (SQRT2 - 2.0) * std::min(dx, dy);
}

int64_t thread_ns() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

void read_all(void* dst, size_t n) {
    if (std::fread(dst, 1, n, stdin) != n) {
        std::fprintf(stderr, "astar_ref: short input\n");
        std::exit(2);
    }
}

}  // namespace

int main() {
    int64_t head[4];
    read_all(head, sizeof head);
    const int64_t w = head[0], h = head[1], nq = head[2], repeats = head[3];
    std::vector<uint8_t> mask(w * h);
    read_all(mask.data(), mask.size());
    std::vector<int64_t> q(4 * nq);
    read_all(q.data(), q.size() * sizeof(int64_t));
    const double cost[8] = {1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2};
    std::vector<double> g(w * h);
    std::vector<int64_t> parent(w * h);
    std::vector<Entry> open;  // a binary heap (std::push_heap / std::pop_heap), reused across queries
    open.reserve(w * h);
    const After after;
    for (int64_t i = 0; i < nq; ++i) {
        const int64_t sx = q[4 * i], sy = q[4 * i + 1], gx = q[4 * i + 2], gy = q[4 * i + 3];
        double length = 0;
        int64_t expanded = 0;
        int64_t best = std::numeric_limits<int64_t>::max();
        for (int64_t r = 0; r < repeats; ++r) {
            const int64_t t0 = thread_ns();
            std::fill(g.begin(), g.end(), std::numeric_limits<double>::infinity());
            open.clear();
            const int64_t s = sy * w + sx, goal = gy * w + gx;
            g[s] = 0.0;
            open.push_back({octile(sx, sy, gx, gy), 0.0, s});
            expanded = 0;
            while (!open.empty()) {
                std::pop_heap(open.begin(), open.end(), after);
                const Entry e = open.back();
                open.pop_back();
                if (e.g > g[e.v]) continue;  // stale
                ++expanded;
                if (e.v == goal) break;
                const int64_t ux = e.v % w, uy = e.v / w;
                const uint8_t moves = mask[e.v];
                for (int d = 0; d < 8; ++d) {
                    if (!((moves >> d) & 1)) continue;
                    const int64_t vx = ux + DX[d], vy = uy + DY[d], v = vy * w + vx;
                    const double nd = e.g + cost[d];
                    if (nd < g[v]) {
                        g[v] = nd;
                        parent[v] = e.v;
                        open.push_back({nd + octile(vx, vy, gx, gy), nd, v});
                        std::push_heap(open.begin(), open.end(), after);
                    }
                }
            }
            length = g[goal];
            const int64_t ns = thread_ns() - t0;
            if (ns < best) best = ns;
        }
        std::printf("%.9f %lld %lld\n", length, (long long)expanded, (long long)best);
    }
    return 0;
}
