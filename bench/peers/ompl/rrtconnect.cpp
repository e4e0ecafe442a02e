// OMPL's RRTConnect on the queries written by `cargo bench -p tmpd-plan --bench rrt_queries`,
// with an exact state validity checker and an exact motion validator for the same circles and
// boxes, so both sides pay the same for collision checks. Prints "ok time_s" or "fail time_s".
#include <ompl/base/MotionValidator.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

struct Obs { bool circle; double cx, cy, a, b; };  // circle: a = radius; box: a, b = half extents
struct Query { double r, sx, sy, gx, gy, lox, loy, hix, hiy; std::vector<Obs> obs; };

static double seg_point(double ax, double ay, double bx, double by, double px, double py) {
  double dx = bx - ax, dy = by - ay, l2 = dx * dx + dy * dy;
  double t = l2 == 0 ? 0 : std::clamp(((px - ax) * dx + (py - ay) * dy) / l2, 0.0, 1.0);
  return std::hypot(ax + t * dx - px, ay + t * dy - py);
}
static double point_box(double px, double py, const Obs &o) {
  double qx = std::fabs(px - o.cx) - o.a, qy = std::fabs(py - o.cy) - o.b;
  return std::hypot(std::max(qx, 0.0), std::max(qy, 0.0)) + std::min(std::max(qx, qy), 0.0);
}
static bool seg_seg_intersect(double ax, double ay, double bx, double by, double cx, double cy, double dx, double dy) {
  auto o = [](double px, double py, double qx, double qy, double rx, double ry) { return (qx - px) * (ry - py) - (qy - py) * (rx - px); };
  double d1 = o(cx, cy, dx, dy, ax, ay), d2 = o(cx, cy, dx, dy, bx, by), d3 = o(ax, ay, bx, by, cx, cy), d4 = o(ax, ay, bx, by, dx, dy);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}
// Exact: is the segment at least r away from the box?
static bool seg_box_clear(double ax, double ay, double bx, double by, const Obs &o, double r) {
  if (point_box(ax, ay, o) < r || point_box(bx, by, o) < r) return false;
  double x0 = o.cx - o.a, x1 = o.cx + o.a, y0 = o.cy - o.b, y1 = o.cy + o.b;
  double cs[4][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  for (int i = 0; i < 4; ++i) {
    double *p = cs[i], *q = cs[(i + 1) % 4];
    if (seg_seg_intersect(ax, ay, bx, by, p[0], p[1], q[0], q[1])) return false;
    if (seg_point(ax, ay, bx, by, p[0], p[1]) < r) return false;
  }
  return true;
}

struct Validity : ob::StateValidityChecker {
  const Query &q;
  Validity(const ob::SpaceInformationPtr &si, const Query &q) : ob::StateValidityChecker(si), q(q) {}
  bool isValid(const ob::State *s) const override {
    auto *v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    for (auto &o : q.obs)
      if ((o.circle ? std::hypot(v[0] - o.cx, v[1] - o.cy) - o.a : point_box(v[0], v[1], o)) < q.r) return false;
    return true;
  }
};

struct Motion : ob::MotionValidator {
  const Query &q;
  Motion(const ob::SpaceInformationPtr &si, const Query &q) : ob::MotionValidator(si), q(q) {}
  bool checkMotion(const ob::State *s1, const ob::State *s2) const override {
    auto *a = s1->as<ob::RealVectorStateSpace::StateType>()->values;
    auto *b = s2->as<ob::RealVectorStateSpace::StateType>()->values;
    if (!si_->isValid(s2)) { invalid_++; return false; }
    for (auto &o : q.obs) {
      bool ok = o.circle ? seg_point(a[0], a[1], b[0], b[1], o.cx, o.cy) - o.a >= q.r : seg_box_clear(a[0], a[1], b[0], b[1], o, q.r);
      if (!ok) { invalid_++; return false; }
    }
    valid_++;
    return true;
  }
  bool checkMotion(const ob::State *s1, const ob::State *s2, std::pair<ob::State *, double> &last) const override {
    bool ok = checkMotion(s1, s2);
    if (!ok) { if (last.first) si_->copyState(last.first, s1); last.second = 0.0; }
    return ok;
  }
};

int main(int argc, char **argv) {
  if (argc < 2) { std::cerr << "usage: rrtconnect QUERIES [TIME_LIMIT_S]\n"; return 2; }
  double limit = argc > 2 ? std::atof(argv[2]) : 1.0;
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  std::ifstream in(argv[1]);
  int n; in >> n;
  for (int k = 0; k < n; ++k) {
    Query q; int m; in >> m >> q.r >> q.sx >> q.sy >> q.gx >> q.gy >> q.lox >> q.loy >> q.hix >> q.hiy;
    for (int i = 0; i < m; ++i) { char t; Obs o; in >> t >> o.cx >> o.cy >> o.a >> o.b; o.circle = t == 'c'; q.obs.push_back(o); }
    auto space = std::make_shared<ob::RealVectorStateSpace>(2);
    ob::RealVectorBounds bounds(2);
    bounds.setLow(0, q.lox + q.r); bounds.setLow(1, q.loy + q.r); bounds.setHigh(0, q.hix - q.r); bounds.setHigh(1, q.hiy - q.r);
    space->setBounds(bounds);
    og::SimpleSetup ss(space);
    auto si = ss.getSpaceInformation();
    ss.setStateValidityChecker(std::make_shared<Validity>(si, q));
    si->setMotionValidator(std::make_shared<Motion>(si, q));
    auto planner = std::make_shared<og::RRTConnect>(si);
    planner->setRange(0.3);
    ss.setPlanner(planner);
    ob::ScopedState<> s(space), g(space);
    s[0] = q.sx; s[1] = q.sy; g[0] = q.gx; g[1] = q.gy;
    ss.setStartAndGoalStates(s, g);
    ss.setup();
    auto t0 = std::chrono::steady_clock::now();
    auto status = ss.solve(limit);
    double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bool ok = status == ob::PlannerStatus::EXACT_SOLUTION;
    std::printf("%s %.9f\n", ok ? "ok" : "fail", t);
  }
}
