// libstartrail_ceres.so: solver/least_squares.h's Problem on Ceres Solver. Built as a
// module (CMake MODULE library) and loaded with dlopen by solver/ceres_module.cc, so that
// only the processes that fit something map Ceres and its shared libraries. It links no
// startrail library: everything it calls back (cost functions, the evaluation callback)
// comes through the interface's virtual functions. Only the entry point is exported.
#include <ceres/ceres.h>

#include <memory>
#include <type_traits>
#include <utility>
#include <vector>

#include "startrail/solver/least_squares.h"

namespace {

namespace ls = startrail::least_squares;

class CostAdapter final : public ceres::CostFunction {
 public:
  explicit CostAdapter(std::unique_ptr<ls::CostFunction> cost) : cost_(std::move(cost)) {
    set_num_residuals(cost_->num_residuals());
    *mutable_parameter_block_sizes() = cost_->parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    return cost_->evaluate(parameters, residuals, jacobians);
  }

 private:
  std::unique_ptr<ls::CostFunction> cost_;
};

class CallbackAdapter final : public ceres::EvaluationCallback {
 public:
  explicit CallbackAdapter(ls::EvaluationCallback* callback) : callback_(callback) {}
  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override {
    callback_->prepare_for_evaluation(evaluate_jacobians, new_evaluation_point);
  }

 private:
  ls::EvaluationCallback* callback_;
};

ceres::Problem::Options problem_options(ceres::EvaluationCallback* callback) {
  ceres::Problem::Options o;
  o.evaluation_callback = callback;
  return o;
}

class CeresProblem final : public ls::Problem {
 public:
  explicit CeresProblem(ls::EvaluationCallback* callback)
      : callback_(callback ? std::make_unique<CallbackAdapter>(callback) : nullptr),
        problem_(problem_options(callback_.get())) {}

  void add_residual_block(std::unique_ptr<ls::CostFunction> cost,
                          const std::vector<double*>& blocks) override {
    problem_.AddResidualBlock(new CostAdapter(std::move(cost)), nullptr, blocks);
  }
  void set_fixed_components(double* block, int size, const std::vector<int>& fixed) override {
    problem_.SetManifold(block, fixed.empty() ? nullptr : new ceres::SubsetManifold(size, fixed));
  }
  ls::SolverSummary solve(const ls::SolverOptions& options) override {
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.max_num_iterations = options.max_iterations;
    so.function_tolerance = options.function_tolerance;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    if (!options.elimination_groups.empty()) {
      // A fresh ordering per solve: Ceres edits it (drops the constant blocks).
      auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
      for (std::size_t g = 0; g < options.elimination_groups.size(); ++g)
        for (double* block : options.elimination_groups[g])
          ordering->AddElementToGroup(block, static_cast<int>(g));
      so.linear_solver_ordering = ordering;
    }
    ceres::Solver::Summary sum;
    ceres::Solve(so, &problem_, &sum);
    ls::SolverSummary out;
    out.usable = sum.IsSolutionUsable();
    out.message = sum.message;
    out.iterations = static_cast<int>(sum.iterations.size());
    out.initial_cost = sum.initial_cost;
    out.final_cost = sum.final_cost;
    return out;
  }

 private:
  std::unique_ptr<CallbackAdapter> callback_;  // before problem_: the problem points at it
  ceres::Problem problem_;
};

}  // namespace

extern "C" __attribute__((visibility("default"))) ls::Problem* startrail_ceres_create_problem(
    int interface_version, ls::EvaluationCallback* callback) {
  static_assert(
      std::is_same_v<decltype(&startrail_ceres_create_problem), StartrailCeresCreateProblem>);
  if (interface_version != ls::kModuleInterfaceVersion) return nullptr;
  return new CeresProblem(callback);
}
