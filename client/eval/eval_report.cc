#include "client/eval/eval_report.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/eval/eval_metrics.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/image/image.h"

namespace vicx {
namespace {

using sim::Embodiment;

constexpr double kNoData = std::numeric_limits<double>::quiet_NaN();  // a cell nobody ran

struct Cell {
  std::vector<RunOutcome> runs;
};

struct Tables {
  int budget = 10;
  std::vector<std::string> tasks;  // in first-seen order, stress task last
  std::vector<Embodiment> embodiments;
  std::vector<TranslatorKind> translators;
  std::map<std::tuple<std::string, Embodiment, TranslatorKind>, Cell> cells;

  std::optional<RunMetrics> Get(const std::string& task, Embodiment e, TranslatorKind k) const {
    auto it = cells.find({task, e, k});
    if (it == cells.end()) return std::nullopt;
    auto m = AggregateRuns(it->second.runs, budget);
    if (!m.ok()) return std::nullopt;
    return *m;
  }
  // Over the union of every non-stress task's runs.
  std::optional<RunMetrics> Overall(Embodiment e, TranslatorKind k) const {
    std::vector<RunOutcome> all;
    for (const std::string& t : tasks) {
      if (t == kStressTask) continue;
      auto it = cells.find({t, e, k});
      if (it != cells.end()) all.insert(all.end(), it->second.runs.begin(), it->second.runs.end());
    }
    if (all.empty()) return std::nullopt;
    auto m = AggregateRuns(all, budget);
    if (!m.ok()) return std::nullopt;
    return *m;
  }
};

std::string Pct(const std::optional<RunMetrics>& m) {
  return m ? absl::StrFormat("%.1f%%", 100.0 * m->success_rate) : "–";
}
std::string PpcText(const std::optional<RunMetrics>& m) {
  return m ? absl::StrFormat("%.2f", m->penalized_planning) : "–";
}
std::string CsvNum(const std::optional<RunMetrics>& m, bool sr) {
  if (!m) return "";
  return sr ? absl::StrFormat("%.4f", m->success_rate)
            : absl::StrFormat("%.4f", m->penalized_planning);
}

std::string Label(TranslatorKind k) {
  switch (k) {
    case TranslatorKind::kTrue:
      return "true-state replay";
    case TranslatorKind::kV2t5:
      return "VICX (V2T-ICON, N=5)";
    case TranslatorKind::kV2t0:
      return "V2T-ICON, N=0";
    case TranslatorKind::kKnn:
      return "kNN (top-5 mean)";
  }
  return "?";
}

// A task's row label; the overall row comes before the stress task's.
std::vector<std::string> RowOrder(const Tables& t) {
  std::vector<std::string> rows;
  for (const std::string& task : t.tasks) {
    if (task != kStressTask) rows.push_back(task);
  }
  return rows;
}

struct Table {
  std::string md, csv;
};

Table SrTable(const Tables& t) {
  Table out;
  out.csv = "embodiment,task";
  for (TranslatorKind k : t.translators)
    absl::StrAppend(&out.csv, ",", TranslatorName(k), "_sr,", TranslatorName(k), "_runs");
  out.csv += "\n";
  for (Embodiment e : t.embodiments) {
    absl::StrAppend(&out.md, "\n**", sim::EmbodimentName(e),
                    "**: closed-loop success rate, C = ", t.budget, "\n\n| Task |");
    for (TranslatorKind k : t.translators) absl::StrAppend(&out.md, " ", Label(k), " |");
    out.md += "\n|---|";
    for (size_t i = 0; i < t.translators.size(); ++i) out.md += "---|";
    out.md += "\n";
    auto row = [&](const std::string& label, const std::string& csv_label, auto get) {
      absl::StrAppend(&out.md, "| ", label, " |");
      absl::StrAppend(&out.csv, sim::EmbodimentName(e), ",", csv_label);
      for (TranslatorKind k : t.translators) {
        const std::optional<RunMetrics> m = get(k);
        absl::StrAppend(&out.md, " ", Pct(m), " |");
        absl::StrAppend(&out.csv, ",", CsvNum(m, true), ",", m ? m->runs : 0);
      }
      out.md += "\n";
      out.csv += "\n";
    };
    for (const std::string& task : RowOrder(t)) {
      row("`" + task + "`", task, [&](TranslatorKind k) { return t.Get(task, e, k); });
    }
    row("**Overall**", "overall", [&](TranslatorKind k) { return t.Overall(e, k); });
    if (std::find(t.tasks.begin(), t.tasks.end(), kStressTask) != t.tasks.end()) {
      row(absl::StrCat("`", kStressTask, "` (stress)"), kStressTask,
          [&](TranslatorKind k) { return t.Get(kStressTask, e, k); });
    }
  }
  return out;
}

Table ContextTable(const Tables& t, Embodiment e) {
  Table out;
  out.csv = "task,sr_5,sr_0,ppc_5,ppc_0,runs_5,runs_0\n";
  absl::StrAppend(
      &out.md, "\n**", sim::EmbodimentName(e),
      "**: V2T-ICON with 5 contexts vs no context, C = ", t.budget,
      "\n\n|  | Success Rate ↑ | | Penalized Planning Count ↓ | |\n"
      "|---|---|---|---|---|\n| Task | 5 Contexts | No Context | 5 Contexts | No Context |\n");
  auto row = [&](const std::string& label, const std::string& csv_label,
                 const std::optional<RunMetrics>& a, const std::optional<RunMetrics>& b) {
    absl::StrAppend(&out.md, "| ", label, " | ", Pct(a), " | ", Pct(b), " | ", PpcText(a), " | ",
                    PpcText(b), " |\n");
    absl::StrAppend(&out.csv, csv_label, ",", CsvNum(a, true), ",", CsvNum(b, true), ",",
                    CsvNum(a, false), ",", CsvNum(b, false), ",", a ? a->runs : 0, ",",
                    b ? b->runs : 0, "\n");
  };
  for (const std::string& task : RowOrder(t)) {
    row("`" + task + "`", task, t.Get(task, e, TranslatorKind::kV2t5),
        t.Get(task, e, TranslatorKind::kV2t0));
  }
  row("**Overall**", "overall", t.Overall(e, TranslatorKind::kV2t5),
      t.Overall(e, TranslatorKind::kV2t0));
  if (std::find(t.tasks.begin(), t.tasks.end(), kStressTask) != t.tasks.end()) {
    row(absl::StrCat("`", kStressTask, "` (stress)"), kStressTask,
        t.Get(kStressTask, e, TranslatorKind::kV2t5), t.Get(kStressTask, e, TranslatorKind::kV2t0));
  }
  return out;
}

std::string SummaryCsv(const Tables& t) {
  std::string csv = "task,embodiment,translator,runs,successes,sr,ppc\n";
  auto line = [&](const std::string& task, Embodiment e, TranslatorKind k,
                  const std::optional<RunMetrics>& m) {
    if (!m) return;
    absl::StrAppend(&csv, task, ",", sim::EmbodimentName(e), ",", TranslatorName(k), ",", m->runs,
                    ",", m->successes, ",",
                    absl::StrFormat("%.4f,%.4f", m->success_rate, m->penalized_planning), "\n");
  };
  for (Embodiment e : t.embodiments) {
    for (TranslatorKind k : t.translators) {
      for (const std::string& task : t.tasks) line(task, e, k, t.Get(task, e, k));
      line("overall", e, k, t.Overall(e, k));
    }
  }
  return csv;
}

// Grouped bar chart: one group per label, one bar per series; values in [0, vmax].
Image BarChart(const std::string& title, const std::vector<std::string>& groups,
               const std::vector<std::string>& series, const std::vector<std::vector<double>>& v,
               double vmax, const std::string& unit) {
  const int W = std::max(640, 90 * int(groups.size()) + 140), H = 480, left = 60, bottom = 170,
            top = 40;
  cv::Mat m(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar colors[] = {{60, 110, 200}, {230, 140, 50}, {80, 170, 90}, {150, 80, 160}};
  const int plot_w = W - left - 20, plot_h = H - top - bottom;
  cv::putText(m, title, {left, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  for (int i = 0; i <= 4; ++i) {
    const int y = top + plot_h - plot_h * i / 4;
    cv::line(m, {left, y}, {left + plot_w, y}, {220, 220, 220}, 1);
    cv::putText(m, absl::StrFormat("%.4g%s", vmax * i / 4, unit), {4, y + 4},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {60, 60, 60}, 1, cv::LINE_AA);
  }
  const double gw = double(plot_w) / std::max<size_t>(1, groups.size());
  const double bw = gw * 0.8 / std::max<size_t>(1, series.size());
  for (size_t g = 0; g < groups.size(); ++g) {
    for (size_t s = 0; s < series.size(); ++s) {
      const double val = std::isnan(v[s][g]) ? 0.0 : std::clamp(v[s][g], 0.0, vmax);
      const int x0 = int(left + g * gw + gw * 0.1 + s * bw);
      const int h = int(plot_h * val / vmax);
      cv::rectangle(m, {x0, top + plot_h - h}, {int(x0 + bw) - 1, top + plot_h}, colors[s % 4],
                    cv::FILLED);
      if (std::isnan(v[s][g])) continue;
      cv::putText(m, absl::StrFormat("%.3g", v[s][g]), {x0, top + plot_h - h - 3},
                  cv::FONT_HERSHEY_SIMPLEX, 0.33, {40, 40, 40}, 1, cv::LINE_AA);
    }
    // Labels rotated by drawing them on a small image and transposing it.
    const std::string& lab = groups[g].size() > 16 ? groups[g].substr(0, 16) : groups[g];
    cv::Mat text(16, bottom - 30, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(text, lab, {2, 12}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
    cv::Mat rot;
    cv::rotate(text, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int x = int(left + g * gw + gw / 2 - 8);
    if (x >= 0 && x + rot.cols <= W && top + plot_h + 4 + rot.rows <= H) {
      rot.copyTo(m(cv::Rect(x, top + plot_h + 4, rot.cols, rot.rows)));
    }
  }
  for (size_t s = 0; s < series.size(); ++s) {
    const int x = left + 10 + int(s) * 150;
    cv::rectangle(m, {x, H - 16}, {x + 12, H - 4}, colors[s % 4], cv::FILLED);
    cv::putText(m, series[s], {x + 16, H - 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1,
                cv::LINE_AA);
  }
  Image img(W, H, 3);
  for (int y = 0; y < H; ++y) {
    const uint8_t* src = m.ptr<uint8_t>(y);
    uint8_t* dst = img.row(y);
    for (int x = 0; x < W; ++x) {  // BGR -> RGB
      dst[3 * x] = src[3 * x + 2];
      dst[3 * x + 1] = src[3 * x + 1];
      dst[3 * x + 2] = src[3 * x];
    }
  }
  return img;
}

// Two charts side by side in one image.
Image Beside(const Image& a, const Image& b) {
  Image out(a.width + b.width, std::max(a.height, b.height), 3);
  std::fill(out.pixels.begin(), out.pixels.end(), 255);
  for (int y = 0; y < a.height; ++y) std::copy(a.row(y), a.row(y) + 3 * a.width, out.row(y));
  for (int y = 0; y < b.height; ++y) {
    std::copy(b.row(y), b.row(y) + 3 * b.width, out.row(y) + 3 * a.width);
  }
  return out;
}

}  // namespace

absl::StatusOr<std::string> WriteEvalReport(const RunLogContents& log, const std::string& dir) {
  Tables t;
  t.budget = log.settings.value("budget", 10);
  if (t.budget < 1) return absl::InvalidArgumentError("run log: budget must be >= 1");
  std::set<std::string> seen_tasks;
  bool stress = false;
  for (const RunRecord& r : log.records) {
    if (r.run.task == kStressTask) {
      stress = true;
    } else if (seen_tasks.insert(r.run.task).second) {
      t.tasks.push_back(r.run.task);
    }
    if (std::find(t.embodiments.begin(), t.embodiments.end(), r.run.embodiment) ==
        t.embodiments.end())
      t.embodiments.push_back(r.run.embodiment);
    if (std::find(t.translators.begin(), t.translators.end(), r.run.translator) ==
        t.translators.end())
      t.translators.push_back(r.run.translator);
    t.cells[{r.run.task, r.run.embodiment, r.run.translator}].runs.push_back({r.success, r.cycles});
  }
  if (log.records.empty()) return absl::FailedPreconditionError("run log: no finished runs yet");
  if (stress) t.tasks.push_back(kStressTask);
  std::sort(t.embodiments.begin(), t.embodiments.end());
  std::sort(t.translators.begin(), t.translators.end());
  VICX_RETURN_IF_ERROR(MakeDirs(dir));

  std::string md = "# VICX closed-loop evaluation\n\nSettings: `" + log.settings.dump() +
                   "`\n\nSR = success rate, PPC = penalized planning count (Appendix B.2), over "
                   "the union of runs; Overall excludes the stress task.\n";
  const Table sr = SrTable(t);
  absl::StrAppend(&md, "\n## Table 1: success rate per task and translator\n", sr.md);
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "table1-sr.md"), sr.md));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "table1-sr.csv"), sr.csv));
  // Meta-World's arm is the training embodiment's Table 2 measured on Meta-World's scenes.
  const std::tuple<Embodiment, const char*, const char*> ctx[] = {
      {Embodiment::kCanonical, "Table 2", "table2-context-canonical"},
      {Embodiment::kIndustrial, "Table 3", "table3-context-industrial"},
      {Embodiment::kMetaWorld, "Table 2 on Meta-World's scenes", "table2-context-metaworld"}};
  for (const auto& [e, title, name] : ctx) {
    if (std::find(t.embodiments.begin(), t.embodiments.end(), e) == t.embodiments.end()) continue;
    const Table c = ContextTable(t, e);
    absl::StrAppend(&md, "\n## ", title, ": in-context references (", sim::EmbodimentName(e), ")\n",
                    c.md);
    VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, absl::StrCat(name, ".md")), c.md));
    VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, absl::StrCat(name, ".csv")), c.csv));
  }
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "summary.csv"), SummaryCsv(t)));

  // Charts.
  std::vector<std::string> groups, series;
  for (TranslatorKind k : t.translators) groups.push_back(TranslatorName(k));
  std::vector<std::vector<double>> sr_v, ppc_v;
  for (Embodiment e : t.embodiments) {
    series.push_back(sim::EmbodimentName(e));
    std::vector<double> a, b;
    for (TranslatorKind k : t.translators) {
      auto m = t.Overall(e, k);
      a.push_back(m ? 100 * m->success_rate : kNoData);
      b.push_back(m ? m->penalized_planning : kNoData);
    }
    sr_v.push_back(a);
    ppc_v.push_back(b);
  }
  VICX_RETURN_IF_ERROR(WritePngAtomic(
      JoinPath(dir, "chart-overall.png"),
      Beside(BarChart("Overall success rate", groups, series, sr_v, 100, "%"),
             BarChart("Overall penalized planning count", groups, series, ppc_v, t.budget, ""))));
  std::vector<std::string> task_groups(t.tasks.begin(), t.tasks.end()), ctx_series;
  std::vector<std::vector<double>> ctx_v;
  for (Embodiment e : t.embodiments) {
    for (TranslatorKind k : {TranslatorKind::kV2t5, TranslatorKind::kV2t0}) {
      ctx_series.push_back(
          absl::StrCat(sim::EmbodimentName(e), k == TranslatorKind::kV2t5 ? " N=5" : " N=0"));
      std::vector<double> v;
      bool any = false;
      for (const std::string& task : t.tasks) {
        auto m = t.Get(task, e, k);
        v.push_back(m ? 100 * m->success_rate : kNoData);
        any = any || m.has_value();
      }
      if (!any) {  // a translator the grid did not run: no series, rather than bars of zero
        ctx_series.pop_back();
        continue;
      }
      ctx_v.push_back(v);
    }
  }
  VICX_RETURN_IF_ERROR(WritePngAtomic(JoinPath(dir, "chart-context.png"),
                                      BarChart("Success rate per task: 5 vs 0 contexts",
                                               task_groups, ctx_series, ctx_v, 100, "%")));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(dir, "report.md"), md));
  return md;
}

}  // namespace vicx
