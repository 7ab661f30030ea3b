#include "startrail/solver/least_squares.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <string>
#include <vector>

#include "startrail/core/error.h"

namespace startrail::least_squares {
namespace {

// y = exp(a x + b) at one x: 1 residual, blocks (a, b) as one block of 2 and a scale s (1).
class ExpCost : public CostFunction {
 public:
  ExpCost(double x, double y) : CostFunction(1, {2, 1}), x_(x), y_(y) {}
  bool evaluate(const double* const* p, double* r, double** j) const override {
    const double e = std::exp(p[0][0] * x_ + p[0][1]);
    r[0] = p[1][0] * e - y_;
    if (j && j[0]) {
      j[0][0] = p[1][0] * e * x_;
      j[0][1] = p[1][0] * e;
    }
    if (j && j[1]) j[1][0] = e;
    return true;
  }

 private:
  double x_, y_;
};

class CountingCallback : public EvaluationCallback {
 public:
  void prepare_for_evaluation(bool, bool new_point) override {
    ++calls;
    if (new_point) ++new_points;
  }
  int calls = 0, new_points = 0;
};

TEST(LeastSquares, CeresModuleFitsAnExponentialExactly) {
  const double a = 0.3, b = -0.7;  // truth
  double ab[2] = {0, 0};
  double s = 1;  // held fixed below: the model is y = exp(a x + b)
  CountingCallback cb;
  auto problem = make_ceres_problem(&cb);
  for (int i = 0; i < 20; ++i) {
    const double x = 0.25 * i;
    problem->add_residual_block(std::make_unique<ExpCost>(x, std::exp(a * x + b)), {ab, &s});
  }
  problem->set_fixed_components(&s, 1, {0});
  SolverOptions o;
  o.max_iterations = 100;
  o.function_tolerance = 1e-14;
  o.elimination_groups = {{&s}, {ab}};
  const SolverSummary sum = problem->solve(o);
  EXPECT_TRUE(sum.usable) << sum.message;
  EXPECT_GT(sum.iterations, 1);
  EXPECT_GT(sum.initial_cost, 1e-3);
  EXPECT_LT(sum.final_cost, 1e-12);  // from > 1e-3; Ceres stops on its parameter tolerance
  EXPECT_NEAR(ab[0], a, 1e-7);
  EXPECT_NEAR(ab[1], b, 1e-7);
  EXPECT_EQ(s, 1);  // fixed
  EXPECT_GT(cb.new_points, 1);
}

TEST(LeastSquares, FreedComponentIsFittedAgain) {
  double ab[2] = {0.3, -0.7};
  double s = 1;
  auto problem = make_ceres_problem(nullptr);
  for (int i = 0; i < 10; ++i) {
    const double x = 0.5 * i;
    problem->add_residual_block(std::make_unique<ExpCost>(x, 2 * std::exp(0.3 * x - 0.7)),
                                {ab, &s});
  }
  problem->set_fixed_components(ab, 2, {0, 1});  // only the scale is free: it must become 2
  problem->set_fixed_components(&s, 1, {});
  SolverOptions o;
  o.function_tolerance = 1e-14;
  EXPECT_TRUE(problem->solve(o).usable);
  EXPECT_NEAR(s, 2, 1e-7);
  EXPECT_EQ(ab[0], 0.3);
  EXPECT_EQ(ab[1], -0.7);
}

TEST(LeastSquares, CandidatesStartBesideTheExecutableAndEndInTheBuildTree) {
  unsetenv("STARTRAIL_CERES_MODULE");
  const std::vector<std::string> c = ceres_module_candidates();
  ASSERT_GE(c.size(), 3u);
  for (const std::string& p : c) EXPECT_NE(p.find("libstartrail_ceres.so"), std::string::npos);
  setenv("STARTRAIL_CERES_MODULE", "/elsewhere/libmine.so", 1);
  EXPECT_EQ(ceres_module_candidates(), std::vector<std::string>{"/elsewhere/libmine.so"});
  unsetenv("STARTRAIL_CERES_MODULE");
}

TEST(LeastSquares, UnloadableModuleIsAnErrorNamingEveryPathTried) {
  const std::string missing = "/nonexistent/dir/libstartrail_ceres.so";
  const std::string not_elf = std::string(STARTRAIL_SOURCE_DIR) + "/README.md";
  try {
    open_first_module({missing, not_elf}, "the test module");
    FAIL() << "no Error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("the test module cannot be loaded"), std::string::npos) << m;
    EXPECT_NE(m.find(missing + ": no such file"), std::string::npos) << m;
    EXPECT_NE(m.find(not_elf + ": "), std::string::npos) << m;
  }
  EXPECT_THROW(open_first_module({}, "the test module"), Error);
}

}  // namespace
}  // namespace startrail::least_squares
