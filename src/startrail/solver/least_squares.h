#pragma once
// A small non-linear least-squares interface (the part of Ceres Solver's API the kinematic
// model uses), solved by Ceres in a separately built module, libstartrail_ceres.so, loaded
// on the first make_ceres_problem() call. Why: Ceres brings ~18 shared libraries (glog,
// gflags, SuiteSparse, METIS, BLAS/LAPACK/ATLAS, gfortran, OpenMP) that every `startrail`
// command would otherwise map and relocate at process start (≈ 7 ms of a 20 ms
// `startrail --version`), whether it fits anything or not.
//
// The problem's objects (cost functions, evaluation callback, parameter blocks) live in the
// caller; the module only adapts them to Ceres and runs the solver. The calls map one-to-one
// onto Ceres' (AddResidualBlock, SetManifold with a SubsetManifold, a ParameterBlockOrdering
// per solve, Solve), so a fit gives the same numbers as calling Ceres directly.
//
// Where the module is looked for, first found wins (ceres_module_candidates()):
//   1. $STARTRAIL_CERES_MODULE, if set (a file path; nothing else is tried then);
//   2. the folder of the running executable (/proc/self/exe): the build folder's startrail;
//   3. <executable folder>/../lib/startrail/ (an installed tree, moved or not; the relative
//      path from the install's bin to its lib folder, e.g. ../lib/x86_64-linux-gnu/startrail);
//   4. the build folder this library was compiled for (test and benchmark programs live in
//      sub-folders of it);
//   5. the installed library folder (CMAKE_INSTALL_FULL_LIBDIR/startrail).
// A module that cannot be loaded, or one built from another version of this header, is an
// Error naming every path tried and why each failed.
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace startrail::least_squares {

// Raised when this header changes in a way that changes the module's binary interface.
inline constexpr int kModuleInterfaceVersion = 1;

// One residual block: residuals r(x_1, …, x_n) of parameter blocks x_i and, when asked, the
// Jacobians (jacobians[i]: num_residuals × block size i, row-major; jacobians or any
// jacobians[i] may be null). Same contract as ceres::CostFunction::Evaluate.
class CostFunction {
 public:
  CostFunction(int num_residuals, std::vector<int> parameter_block_sizes)
      : num_residuals_(num_residuals), block_sizes_(std::move(parameter_block_sizes)) {}
  virtual ~CostFunction() = default;
  virtual bool evaluate(const double* const* parameters, double* residuals,
                        double** jacobians) const = 0;
  int num_residuals() const { return num_residuals_; }
  const std::vector<int>& parameter_block_sizes() const { return block_sizes_; }

 private:
  int num_residuals_;
  std::vector<int> block_sizes_;
};

// Called before the cost functions are evaluated at a point (ceres::EvaluationCallback).
class EvaluationCallback {
 public:
  virtual ~EvaluationCallback() = default;
  virtual void prepare_for_evaluation(bool evaluate_jacobians, bool new_evaluation_point) = 0;
};

// Levenberg–Marquardt with the DENSE_SCHUR linear solver, one thread, silent.
struct SolverOptions {
  int max_iterations = 50;
  double function_tolerance = 1e-6;  // relative cost change to stop at
  // Elimination order: the blocks of group 0 are eliminated first (Schur complement), then
  // group 1, …; every parameter block of the problem in exactly one group.
  std::vector<std::vector<double*>> elimination_groups;
};

// ceres::Solver::Summary, the fields the callers use.
struct SolverSummary {
  bool usable = false;                      // IsSolutionUsable()
  std::string message;                      // why the solver stopped
  int iterations = 0;                       // iterations run (incl. the 0th, as Ceres counts them)
  double initial_cost = 0, final_cost = 0;  // ½Σ‖residual block‖²
};

class Problem {
 public:
  virtual ~Problem() = default;
  // Takes the cost function; `blocks` point at caller-owned parameters that must outlive
  // the problem, with the sizes cost->parameter_block_sizes() gives.
  virtual void add_residual_block(std::unique_ptr<CostFunction> cost,
                                  const std::vector<double*>& blocks) = 0;
  // Holds the listed components of a block (of `size` values) at their current values;
  // empty `fixed` frees all of them again (ceres::SubsetManifold / SetManifold(nullptr)).
  virtual void set_fixed_components(double* block, int size, const std::vector<int>& fixed) = 0;
  // Solves in place (the parameter blocks hold the solution).
  virtual SolverSummary solve(const SolverOptions& options) = 0;
};

// A new problem solved by Ceres; `callback` (may be null) must outlive it. Loads the module
// on the first call (thread-safe); Error when it cannot be loaded.
std::unique_ptr<Problem> make_ceres_problem(EvaluationCallback* callback);

// Loads the module now (make_ceres_problem() does on its first call); Error if it cannot.
void load_ceres_module();

// The module's file paths in the order they are tried (see above).
std::vector<std::string> ceres_module_candidates();

// dlopen()s the first loadable of `paths`; Error naming each path and why it failed (for
// `what`, e.g. "the Ceres solver module"). Exposed for tests.
void* open_first_module(const std::vector<std::string>& paths, const std::string& what);

}  // namespace startrail::least_squares

// The module's entry point (C linkage, looked up with dlsym): a new problem, or null if
// `interface_version` is not the module's kModuleInterfaceVersion.
extern "C" {
using StartrailCeresCreateProblem =
    startrail::least_squares::Problem* (*)(int interface_version,
                                           startrail::least_squares::EvaluationCallback* callback);
}
#define STARTRAIL_CERES_CREATE_PROBLEM "startrail_ceres_create_problem"
