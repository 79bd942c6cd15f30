// ardop-arm-design: the paper's arm design study (section 2.3, eq. 1-6) from
// the robot description: T1 and T2 over L1 with L1 + L2 fixed, the worst-case
// budgets, the feasible range of L1, a PNG like Fig. 7, and where this
// arithmetic and the paper's stated range (16-24 cm) disagree and why.
// Offline (no LCM). Exit 1 if the description's own L1 is not feasible.
//
//   ardop-arm-design [--config FILE] [--png FILE] [--step CM]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ardop/experiments/arm_design.hpp"

namespace {

using namespace ardop;
using namespace ardop::experiments;

constexpr double kCm = 100.0;                          // cm per m
constexpr double kKgCm = ardop::kNewtonMetresPerKgCm;  // N·m per kg·cm
constexpr double kEliminated_kgcm = -10;               // Fig. 7 draws eliminated points here
// The paper's reading of Fig. 7 (section 2.3), the claim we compare with.
constexpr double kPaperMinL1_m = 0.16;
constexpr double kPaperMaxL1_m = 0.24;

const char* kUsage =
    "usage: ardop-arm-design [--config FILE] [--png FILE] [--step CM]\n"
    "  The arm torque study of the paper (section 2.3) from the robot description:\n"
    "  T1, T2 over L1 with L1 + L2 fixed, the feasible range under the worst case,\n"
    "  and a plot like Fig. 7 (default ardop-arm-design.png). No bus.\n"
    "  --config FILE  robot description (default $ARDOP_CONFIG or config/ardop.yaml)\n"
    "  --png FILE     where to write the plot\n"
    "  --step CM      sampling step of the curves, cm (default 0.1)\n";

void draw_plot(const ArmDesignStudy& study, double chosen_L1_m, const std::string& path) {
  const int width = 900, height = 560, left = 80, right = 30, top = 50, bottom = 70;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const double x_max = study.reach_m * kCm, y_min = -15, y_max = 45;
  auto px = [&](double L1_cm, double torque_kgcm) {
    return cv::Point(
        static_cast<int>(left + (width - left - right) * L1_cm / x_max),
        static_cast<int>(top + (height - top - bottom) * (y_max - torque_kgcm) / (y_max - y_min)));
  };
  const cv::Scalar black(0, 0, 0), grey(180, 180, 180), blue(200, 90, 20), red(30, 30, 210),
      green(210, 245, 210), paper(0, 140, 255);
  if (!study.feasible.empty) {
    cv::rectangle(image, px(study.feasible.min_L1_m * kCm, y_max),
                  px(study.feasible.max_L1_m * kCm, y_min), green, cv::FILLED);
  }
  for (int x = 0; x <= x_max; x += 2) {
    cv::line(image, px(x, y_min), px(x, y_max), cv::Scalar(235, 235, 235));
    if (x % 4 == 0) {
      cv::putText(image, std::to_string(x), px(x, y_min) + cv::Point(-8, 20),
                  cv::FONT_HERSHEY_SIMPLEX, 0.45, black);
    }
  }
  for (int y = -10; y <= y_max; y += 5) {
    cv::line(image, px(0, y), px(x_max, y), cv::Scalar(235, 235, 235));
    cv::putText(image, std::to_string(y), px(0, y) + cv::Point(-35, 5), cv::FONT_HERSHEY_SIMPLEX,
                0.45, black);
  }
  cv::rectangle(image, px(0, y_max), px(x_max, y_min), black);
  for (double L1 : {kPaperMinL1_m, kPaperMaxL1_m}) {
    cv::line(image, px(L1 * kCm, y_min), px(L1 * kCm, y_max), paper, 1, cv::LINE_AA);
  }
  cv::line(image, px(chosen_L1_m * kCm, y_min), px(chosen_L1_m * kCm, y_max), black, 1);
  for (double budget : {study.shoulder_budget_nm, study.elbow_budget_nm}) {
    for (double x = 0; x < x_max; x += 1.0) {  // dashed
      cv::line(image, px(x, budget / kKgCm), px(x + 0.5, budget / kKgCm), grey, 1);
    }
  }
  // The raw torques thin, the paper's eliminated curves (infeasible -> -10) thick.
  for (size_t i = 1; i < study.points.size(); ++i) {
    const auto& a = study.points[i - 1];
    const auto& b = study.points[i];
    cv::line(image, px(a.L1_m * kCm, a.shoulder_nm / kKgCm),
             px(b.L1_m * kCm, b.shoulder_nm / kKgCm), blue, 1, cv::LINE_AA);
    cv::line(image, px(a.L1_m * kCm, a.elbow_nm / kKgCm), px(b.L1_m * kCm, b.elbow_nm / kKgCm), red,
             1, cv::LINE_AA);
    auto shown = [](const ArmDesignPoint& p, double torque_nm) {
      return p.feasible ? torque_nm / kKgCm : kEliminated_kgcm;
    };
    cv::line(image, px(a.L1_m * kCm, shown(a, a.shoulder_nm)),
             px(b.L1_m * kCm, shown(b, b.shoulder_nm)), blue, 3, cv::LINE_AA);
    cv::line(image, px(a.L1_m * kCm, shown(a, a.elbow_nm)), px(b.L1_m * kCm, shown(b, b.elbow_nm)),
             red, 3, cv::LINE_AA);
  }
  auto text = [&](const std::string& s, cv::Point at, const cv::Scalar& color) {
    cv::putText(image, s, at, cv::FONT_HERSHEY_SIMPLEX, 0.5, color, 1, cv::LINE_AA);
  };
  char buffer[160];
  std::snprintf(buffer, sizeof buffer,
                "ARDOP arm torques (eq. 1, 2), L1 + L2 = %.0f cm; infeasible points at -10",
                study.reach_m * kCm);
  text(buffer, cv::Point(left, 30), black);
  text("L1 (cm)", cv::Point(width / 2 - 30, height - 25), black);
  text("kg.cm", cv::Point(15, top - 10), black);
  text("T1 (S1)", px(2, study.points.front().shoulder_nm / kKgCm + 2), blue);
  text("T2 (S2)", px(2, study.points.front().elbow_nm / kKgCm - 3), red);
  std::snprintf(buffer, sizeof buffer, "T1wc %.0f", study.shoulder_budget_nm / kKgCm);
  text(buffer, px(x_max - 7, study.shoulder_budget_nm / kKgCm + 1), grey * 0.6);
  std::snprintf(buffer, sizeof buffer, "T2wc %.0f", study.elbow_budget_nm / kKgCm);
  text(buffer, px(x_max - 7, study.elbow_budget_nm / kKgCm + 1), grey * 0.6);
  if (!study.feasible.empty) {
    std::snprintf(buffer, sizeof buffer, "feasible %.1f-%.1f cm", study.feasible.min_L1_m * kCm,
                  study.feasible.max_L1_m * kCm);
    text(buffer, px(study.feasible.min_L1_m * kCm, y_max - 3), cv::Scalar(0, 120, 0));
  }
  text("paper 16-24 cm", px(kPaperMinL1_m * kCm + 0.3, y_min + 2), paper);
  if (!cv::imwrite(path, image)) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char** argv) {
  std::string config = default_robot_description_path();
  std::string png = "ardop-arm-design.png";
  double step_cm = 0.1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (arg == "--config" && has_value) {
      config = argv[++i];
    } else if (arg == "--png" && has_value) {
      png = argv[++i];
    } else if (arg == "--step" && has_value) {
      char* end = nullptr;
      step_cm = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(step_cm > 0 && step_cm < 10)) {
        std::fprintf(stderr,
                     "ardop-arm-design: error: --step %s: must be a number of cm in (0, 10)\n",
                     argv[i]);
        return 2;
      }
    } else {
      std::fprintf(stderr, "ardop-arm-design: error: unknown or incomplete option %s\n%s",
                   arg.c_str(), kUsage);
      return 2;
    }
  }
  try {
    const RobotDescription robot = load_robot_description(config);
    const ArmDesignStudy study = study_arm_design(robot, step_cm / kCm);
    std::printf("arm design (paper section 2.3) from %s\n", config.c_str());
    std::printf(
        "reach L1 + L2 = %.1f cm, l_eef = %.1f cm, m = %.3f kg, m_p = %.2f kg, K = %.3g kg/cm\n",
        study.reach_m * kCm, robot.lengths.l_eef * kCm, robot.dynamics.servo_mass,
        robot.dynamics.payload_mass, robot.dynamics.link_mass_per_length / kCm);
    std::printf("worst-case budgets (eq. 6): T1wc = %.2f kg.cm, T2wc = %.2f kg.cm\n",
                study.shoulder_budget_nm / kKgCm, study.elbow_budget_nm / kKgCm);
    std::printf("%8s %10s %10s %s\n", "L1 cm", "T1 kg.cm", "T2 kg.cm", "eq. 6");
    for (int L1_cm = 1; L1_cm < study.reach_m * kCm - 0.5; ++L1_cm) {
      const ArmDesignPoint p = evaluate_design(robot, L1_cm / kCm);
      std::printf(
          "%8d %10.2f %10.2f %s\n", L1_cm, p.shoulder_nm / kKgCm, p.elbow_nm / kKgCm,
          p.feasible ? "ok"
                     : (p.shoulder_nm >= study.shoulder_budget_nm ? "T1 too high" : "T2 too high"));
    }
    double max_eq45_error_nm = 0;
    for (const auto& p : study.points) {
      max_eq45_error_nm = std::max({max_eq45_error_nm,
                                    std::abs(p.shoulder_nm - paper_eq4_shoulder_nm(robot, p.L1_m)),
                                    std::abs(p.elbow_nm - paper_eq5_elbow_nm(robot, p.L1_m))});
    }
    std::printf(
        "eq. 4 and 5 agree with eq. 1 and 2 after L2 = reach - L1: max difference %.1e kg.cm\n",
        max_eq45_error_nm / kKgCm);
    if (study.feasible.empty) {
      std::printf("arm-design: no feasible L1\n");
      return 1;
    }
    const double lo = study.feasible.min_L1_m, hi = study.feasible.max_L1_m;
    std::printf("feasible L1 (T1 < T1wc and T2 < T2wc): %.2f-%.2f cm\n", lo * kCm, hi * kCm);

    // Where the paper's 16-24 cm disagrees, and readings that would explain it.
    const ArmDesignPoint at_min = evaluate_design(robot, kPaperMinL1_m);
    const ArmDesignPoint at_max = evaluate_design(robot, kPaperMaxL1_m);
    std::printf(
        "paper: 16-24 cm. At L1 = 16 cm T2 = %.2f kg.cm (%+.1f %% of T2wc), "
        "at 24 cm T1 = %.2f kg.cm (%+.1f %% of T1wc): both ends break eq. 6.\n",
        at_min.elbow_nm / kKgCm, 100 * (at_min.elbow_nm / study.elbow_budget_nm - 1),
        at_max.shoulder_nm / kKgCm, 100 * (at_max.shoulder_nm / study.shoulder_budget_nm - 1));
    std::printf(
        "T1 barely depends on L1 (eq. 4: slope m = %.3f kg.cm per cm), so the upper end is "
        "set by T1 near its budget; the lower end by T2.\n",
        robot.dynamics.servo_mass);
    std::printf("16-24 cm would need a worst-case factor <= %.2f instead of %.2f.\n",
                worst_case_factor_for_range(robot, kPaperMinL1_m, kPaperMaxL1_m),
                robot.dynamics.worst_case_factor);
    for (double sample_cm : {1.0, 2.0, 4.0}) {
      const SampledReading r = read_sampled_plot(robot, sample_cm / kCm);
      std::printf(
          "a plot sampled every %.0f cm: feasible samples %.0f-%.0f cm; the curves drop to "
          "-10 at %.0f and %.0f cm%s\n",
          sample_cm, r.first_feasible_m * kCm, r.last_feasible_m * kCm, r.span_min_m * kCm,
          r.span_max_m * kCm,
          std::abs(r.span_min_m - kPaperMinL1_m) < 1e-9 &&
                  std::abs(r.span_max_m - kPaperMaxL1_m) < 1e-9
              ? "  <- reproduces the paper's 16-24 cm"
              : "");
    }
    std::printf(
        "a possible cause (the paper gives neither its step nor how it read the plot): "
        "Fig. 7 read between the eliminated neighbours of the feasible samples; "
        "the continuous model gives the range above\n");
    draw_plot(study, robot.lengths.L1, png);
    std::printf("plot written to %s\n", png.c_str());
    const bool chosen_ok = evaluate_design(robot, robot.lengths.L1).feasible;
    std::printf(
        "arm-design: feasible L1 %.1f-%.1f cm (paper: 16-24 cm); the description's L1 = "
        "%.1f cm is %s\n",
        lo * kCm, hi * kCm, robot.lengths.L1 * kCm, chosen_ok ? "feasible" : "NOT feasible");
    return chosen_ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ardop-arm-design: error: %s\n", e.what());
    return 1;
  }
}
