// The command-line tool end to end: outputs, report fields, exit codes.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

struct Result {
  int status;
  std::string output;
};

Result run_cli(const std::string& arguments) {
  const std::string command = std::string(HETSIM_CLI) + " " + arguments + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  Result r{-1, ""};
  if (!pipe) return r;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) r.output += buffer;
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string temp_path(const std::string& name) { return ::testing::TempDir() + "hetsim_cli_" + name; }

std::string scene(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

TEST(Cli, RunWritesTheCsvAndTheReport) {
  for (const std::string mode : {"gpu", "reference"}) {
    const std::string csv = temp_path(mode + ".csv"), report = temp_path(mode + ".json");
    const Result r = run_cli("run " + scene("settling_column.json") + " --steps 30 --mode " + mode +
                             " --out " + csv + " --report " + report);
    ASSERT_EQ(r.status, 0) << r.output;
    std::ifstream in(csv);
    std::string header;
    std::getline(in, header);
    EXPECT_EQ(header, "group,id,x,y,vx,vy,radius");
    int rows = 0;
    for (std::string line; std::getline(in, line);) {
      if (rows == 0) {
        EXPECT_EQ(line.rfind("small,0,", 0), 0u) << line;
      }
      ++rows;
    }
    EXPECT_EQ(rows, 3000);
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
    EXPECT_EQ(j["steps"], 30);
    EXPECT_EQ(j["small_count"], 3000);
    EXPECT_EQ(j["large_count"], 0);
    EXPECT_EQ(j["mode"], mode);
    EXPECT_GT(j["dt"].get<double>(), 0.0);
    for (const char* key : {"median", "p10", "p90"}) EXPECT_GT(j["step_ms"][key].get<double>(), 0.0);
    EXPECT_LE(j["step_ms"]["p10"].get<double>(), j["step_ms"]["p90"].get<double>());
    EXPECT_GT(j["kinetic_energy"].get<double>(), 0.0);
    EXPECT_EQ(j["momentum"].size(), 2u);
  }
}

TEST(Cli, AFluidReportHoldsItsDensityAndTheWallTimePerSimulatedSecond) {
  const std::string report = temp_path("fluid_report.json");
  const Result r = run_cli("run " + scene("hydrostatic.json") + " --steps 20 --mode cpu --quiet --report " + report);
  ASSERT_EQ(r.status, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
  const nlohmann::json& density = j["fluid"]["relative_density"];
  // The column starts on its rest lattice: near rest density, the free
  // surface's particles below it.
  EXPECT_NEAR(density["mean"].get<double>(), 1.0, 0.05);
  EXPECT_LT(density["mean_abs_deviation"].get<double>(), 0.05);
  EXPECT_LT(density["mean_compression"].get<double>(), 0.01);
  EXPECT_LT(density["min"].get<double>(), density["max"].get<double>());
  EXPECT_GT(j["wall_s_per_simulated_s"].get<double>(), 0.0);
  // A granular report has no fluid section.
  const std::string grains = temp_path("grains_report.json");
  ASSERT_EQ(run_cli("run " + scene("head_on.json") + " --steps 5 --quiet --mode reference --report " + grains).status, 0);
  EXPECT_FALSE(nlohmann::json::parse(std::ifstream(grains)).contains("fluid"));
}

TEST(Cli, GpuAndReferenceWriteTheSameCsv) {
  const std::string a = temp_path("same_gpu.csv"), b = temp_path("same_ref.csv");
  ASSERT_EQ(run_cli("run " + scene("head_on.json") + " --steps 400 --quiet --out " + a).status, 0);
  ASSERT_EQ(run_cli("run " + scene("head_on.json") + " --steps 400 --quiet --mode reference --out " + b).status, 0);
  std::stringstream sa, sb;
  sa << std::ifstream(a).rdbuf();
  sb << std::ifstream(b).rdbuf();
  EXPECT_EQ(sa.str(), sb.str());
  EXPECT_NE(sa.str().find("large,1,"), std::string::npos);
}

TEST(Cli, BadSceneNamesFileFieldAndValueAndRunsNothing) {
  const std::string bad = temp_path("bad.json"), csv = temp_path("bad.csv");
  std::ofstream(bad) << R"({"domain": {"min": [0, 0], "max": [1, 1]}, "material": {"stiffness": 1e5,
    "restitution": 1.5}, "small": {"radius": 0.01, "density": 1, "particles": [[0.5, 0.5, 0, 0]]}})";
  std::remove(csv.c_str());
  const Result r = run_cli("run " + bad + " --out " + csv);
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("material.restitution"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1.5"), std::string::npos) << r.output;
  EXPECT_FALSE(std::ifstream(csv).good()) << "a bad scene still wrote output";
}

// The fluid runs end to end in the cpu mode, and in the device modes with
// the same output.
TEST(Cli, AFluidRunsInEveryModeWithTheSameOutput) {
  const std::string csv = temp_path("dam_break.csv");
  std::remove(csv.c_str());
  const Result ok = run_cli("run " + scene("dam_break.json") + " --mode cpu --steps 20 --quiet --out " + csv);
  EXPECT_EQ(ok.status, 0) << ok.output;
  std::ifstream in(csv);
  std::stringstream expected;
  expected << in.rdbuf();
  int lines = 0;
  for (std::string line; std::getline(expected, line);) ++lines;
  EXPECT_EQ(lines, 1 + 2048);
  for (const char* mode : {"hetero", "gpu"}) {
    const std::string out = temp_path(std::string("dam_break_") + mode + ".csv");
    const Result r = run_cli("run " + scene("dam_break.json") + " --mode " + mode + " --steps 20 --quiet --out " + out);
    EXPECT_EQ(r.status, 0) << mode << ": " << r.output;
    std::ifstream got(out);
    std::stringstream text;
    text << got.rdbuf();
    EXPECT_EQ(text.str(), expected.str()) << mode;
  }
}

TEST(Cli, BlowUpExitsWithStatus3AndWritesTheLastGoodState) {
  const std::string s = temp_path("fast.json"), csv = temp_path("fast.csv"), report = temp_path("fast_report.json");
  std::ofstream(s) << R"({"domain": {"min": [-1, -1], "max": [1, 1]}, "dt": 1e-3,
    "material": {"stiffness": 10, "restitution": 0.5},
    "small": {"radius": 0.01, "density": 1000, "particles": [[0, 0, 0, 0], [0.5, 0, 50, 0]]}})";
  const Result r = run_cli("run " + s + " --steps 10 --out " + csv + " --report " + report);
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("small particle 1"), std::string::npos) << r.output;
  std::ifstream in(csv);
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(second, "small,1,0.5,0,50,0,0.00999999978");  // untouched initial state
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_EQ(j["status"], "blow_up");
  EXPECT_EQ(j["steps"], 0);
}

TEST(Cli, UsageErrorsExitWithStatus2) {
  EXPECT_EQ(run_cli("").status, 2);
  EXPECT_EQ(run_cli("run").status, 2);
  EXPECT_EQ(run_cli("run x.json --steps many").status, 2);
  EXPECT_EQ(run_cli("run x.json --mode quantum").status, 2);
  EXPECT_EQ(run_cli("frobnicate").status, 2);
  const Result missing = run_cli("run /nonexistent/scene.json");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.output.find("/nonexistent/scene.json"), std::string::npos);
}

TEST(Cli, BadValuesAreNamedWithTheirOption) {
  const struct {
    const char* arguments;
    const char* option;
    const char* value;
  } cases[] = {{"run x.json --steps abc", "--steps", "'abc'"},
               {"run x.json --threads -1", "--threads", "'-1'"},
               {"run x.json --pocl-threads 2.5", "--pocl-threads", "'2.5'"},
               {"run x.json --mode quantum", "--mode", "'quantum'"},
               {"run x.json --memory both", "--memory", "'both'"},
               {"run x.json --sort sideways", "--sort", "'sideways'"},
               {"profile x.json --steps 0", "--steps", "'0'"},
               {"profile x.json --runs shared,warp", "--runs", "'warp'"},
               {"profile x.json --window-ms -3", "--window-ms", "'-3'"}};
  for (const auto& c : cases) {
    const Result r = run_cli(c.arguments);
    EXPECT_EQ(r.status, 2) << c.arguments << "\n" << r.output;
    EXPECT_NE(r.output.find(std::string(c.option) + ": "), std::string::npos) << c.arguments << "\n" << r.output;
    EXPECT_NE(r.output.find(c.value), std::string::npos) << c.arguments << "\n" << r.output;
  }
  const Result unknown = run_cli("frobnicate");
  EXPECT_NE(unknown.output.find("unknown command 'frobnicate'"), std::string::npos) << unknown.output;
}

TEST(Cli, HelpListsTheCommandsAndEachCommandsOptions) {
  for (const char* arguments : {"--help", "-h", "help"}) {
    const Result r = run_cli(arguments);
    EXPECT_EQ(r.status, 0) << arguments;
    for (const char* word : {"run", "profile", "devices", "Exit status: 0 ok, 1 bad input or device error, 2 usage, 3 blow-up"})
      EXPECT_NE(r.output.find(word), std::string::npos) << arguments << ": no '" << word << "'\n" << r.output;
  }
  const Result run = run_cli("run --help");
  EXPECT_EQ(run.status, 0);
  for (const char* word : {"SCENE", "--steps", "--mode hetero|gpu|cpu|reference", "--memory shared|copy",
                           "--sort off|incremental|full", "--threads", "--pocl-threads", "--device", "--out", "--report",
                           "--quiet", "(default 1000)"})
    EXPECT_NE(run.output.find(word), std::string::npos) << "run --help: no '" << word << "'\n" << run.output;
  const Result profile = run_cli("profile --help");
  EXPECT_EQ(profile.status, 0);
  for (const char* word : {"--steps", "--runs", "--window-ms", "--out", "(default shared,copy)"})
    EXPECT_NE(profile.output.find(word), std::string::npos) << "profile --help: no '" << word << "'\n" << profile.output;
}

TEST(Cli, DevicesListsAtLeastOneDevice) {
  const Result r = run_cli("devices");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("0: "), std::string::npos);
  EXPECT_NE(r.output.find("SVM"), std::string::npos);
}

}  // namespace
