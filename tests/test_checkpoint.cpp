// Checkpoint and resume (hetsim/checkpoint.h): a run of 2N steps against N
// steps, a checkpoint, and N more steps in a new Simulation, bit for bit,
// in every mode, memory, sort and thread count, and across modes; Box2D's
// bodies within a measured bound; every damaged checkpoint refused with a
// message naming its file. The CLI's --checkpoint/--resume and its clean
// stop on SIGINT are in CheckpointCli.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "hetsim/checkpoint.h"
#include "host/errors.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

struct Config {
  Mode mode;
  bool shared;
  SortMode sort;
};

std::string name(const Config& c) {
  return std::string(mode_name(c.mode)) + (c.shared ? "" : " copy") + " sort " + sort_mode_name(c.sort);
}

// N steps, a checkpoint through its bytes, a new Simulation restored from
// it, N more steps.
Simulation resumed(const Scene& scene, SimulationOptions write, SimulationOptions read, int first, int then) {
  Simulation writer(scene, write);
  test::run(writer, first);
  const std::string bytes = encode_checkpoint(writer.state(), writer.scene_identity());
  Simulation reader(scene, read);
  reader.restore(decode_checkpoint(bytes, reader.scene_identity(), "<bytes>"));
  test::run(reader, then);
  return reader;
}

const Config kEveryConfig[] = {
    {Mode::reference, true, SortMode::off},     {Mode::cpu, true, SortMode::off},
    {Mode::cpu, true, SortMode::incremental},   {Mode::cpu, true, SortMode::full},
    {Mode::hetero, true, SortMode::off},        {Mode::hetero, true, SortMode::incremental},
    {Mode::hetero, false, SortMode::incremental}, {Mode::hetero, false, SortMode::full},
    {Mode::gpu, true, SortMode::off},
};

// The same state, bit for bit: the particles by id, the slots' order, the
// step and time, the hetero sort's pending order and the walls (the whole
// checkpoint's bytes).
void expect_same_state(Simulation& straight, Simulation& resumed, const std::string& what) {
  EXPECT_EQ(test::first_difference(resumed.particles(), straight.particles()), "") << what;
  EXPECT_EQ(resumed.steps_taken(), straight.steps_taken()) << what;
  EXPECT_EQ(resumed.time(), straight.time()) << what;
  EXPECT_EQ(resumed.small_slot_ids(), straight.small_slot_ids()) << what;
  EXPECT_TRUE(encode_checkpoint(resumed.state(), 0) == encode_checkpoint(straight.state(), 0)) << what;
}

// Grains with large particles in a rocking box: resumed at the other thread
// count than the one that wrote the checkpoint.
TEST(Checkpoint, ResumeIsBitIdenticalInEveryModeSortAndThreadCount) {
  const Scene scene = test::random_scene(7, 600, 8);
  constexpr int kHalf = 40;
  for (const Config& c : kEveryConfig) {
    for (const int threads : {1, 2}) {
      const SimulationOptions here{c.mode, "", threads, c.shared, c.sort};
      SimulationOptions other = here;
      other.threads = 3 - threads;
      Simulation straight(scene, here);
      test::run(straight, 2 * kHalf);
      Simulation again = resumed(scene, here, other, kHalf, kHalf);
      expect_same_state(straight, again, name(c) + ", written at " + std::to_string(threads) + " threads");
    }
  }
}

// Both fluid solvers, on the host and on the device.
TEST(Checkpoint, ResumeIsBitIdenticalForBothFluids) {
  for (const char* file : {"dam_break.json", "dam_break_sph.json"}) {
    const Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/" + file);
    for (const Config& c : {Config{Mode::reference, true, SortMode::off}, Config{Mode::cpu, true, SortMode::incremental},
                            Config{Mode::hetero, true, SortMode::incremental}, Config{Mode::gpu, false, SortMode::off}}) {
      const SimulationOptions options{c.mode, "", 2, c.shared, c.sort};
      Simulation straight(scene, options);
      test::run(straight, 30);
      Simulation again = resumed(scene, options, options, 15, 15);
      expect_same_state(straight, again, std::string(file) + " " + name(c));
    }
  }
}

// A checkpoint written in one mode resumes in another (the modes agree bit
// for bit; a hetero order still pending is applied at once elsewhere, so
// only the slots may differ).
TEST(Checkpoint, ResumesInAnotherMode) {
  const Scene scene = test::random_scene(11, 500, 6);
  Simulation straight(scene, {Mode::reference, ""});
  test::run(straight, 60);
  const SimulationOptions sorted_hetero{Mode::hetero, "", 2, true, SortMode::incremental};
  for (const SimulationOptions& read : {SimulationOptions{Mode::reference, ""}, SimulationOptions{Mode::cpu, "", 1},
                                        SimulationOptions{Mode::gpu, ""}, SimulationOptions{Mode::hetero, "", 2, false}}) {
    Simulation again = resumed(scene, sorted_hetero, read, 30, 30);
    EXPECT_EQ(test::first_difference(again.particles(), straight.particles()), "") << mode_name(read.mode);
  }
  Simulation back = resumed(scene, {Mode::cpu, "", 1, true, SortMode::full}, sorted_hetero, 30, 30);
  EXPECT_EQ(test::first_difference(back.particles(), straight.particles()), "") << "cpu to hetero";
}

// The cpu step stops copying the ids while both of its state buffers hold
// the same ones. A simulation that has run takes a checkpoint whose
// particles are in another order (a sorted run's): it must copy them again.
TEST(Checkpoint, RestoresAnotherOrderIntoACpuSimulationThatHasRun) {
  const Scene scene = test::random_scene(11, 500, 6);
  Simulation sorted(scene, {Mode::cpu, "", 1, true, SortMode::full});
  test::run(sorted, 30);
  Simulation reader(scene, {Mode::cpu, "", 1});
  test::run(reader, 30);  // its two buffers now hold the same ids, in the fill's order
  ASSERT_NE(sorted.state().small.id, reader.state().small.id) << "the sorted run's order must differ";
  reader.restore(
      decode_checkpoint(encode_checkpoint(sorted.state(), sorted.scene_identity()), reader.scene_identity(), "<bytes>"));
  Simulation straight(scene, {Mode::reference, ""});
  test::run(straight, 30);
  // After each of the next steps (ids copied from the wrong buffer would
  // take the other buffer's order every other step).
  for (int step = 31; step <= 34; ++step) {
    test::run(straight, 1);
    test::run(reader, 1);
    ASSERT_EQ(test::first_difference(reader.particles(), straight.particles()), "") << "step " << step;
  }
}

// The neighbour lists' skin changes the cost, not the bits, and is not part
// of the scene's identity: a checkpoint written without lists resumes with
// them, and back, in every mode that has them.
TEST(Checkpoint, ResumesAtAnotherNeighbourSkin) {
  Scene without = test::random_scene(13, 600, 8);
  without.neighbour_skin = 0.0f;
  Scene with = without;
  with.neighbour_skin = 0.05f;
  Simulation straight(without, {Mode::reference, ""});
  test::run(straight, 80);
  for (Mode mode : {Mode::cpu, Mode::hetero, Mode::gpu}) {
    for (bool lists_first : {false, true}) {
      Simulation writer(lists_first ? with : without, {mode, ""});
      test::run(writer, 40);
      Simulation reader(lists_first ? without : with, {mode, ""});
      ASSERT_EQ(reader.scene_identity(), writer.scene_identity());
      reader.restore(decode_checkpoint(encode_checkpoint(writer.state(), writer.scene_identity()),
                                       reader.scene_identity(), "<bytes>"));
      test::run(reader, 40);
      const std::string what = std::string(mode_name(mode)) + (lists_first ? ", lists to none" : ", none to lists");
      EXPECT_EQ(test::first_difference(reader.particles(), straight.particles()), "") << what;
      EXPECT_EQ(reader.neighbour_list_builds() > 0, !lists_first) << what;
    }
  }
}

// What the demo changes between steps: a wall group's motion and a dragged
// large particle, both kept.
TEST(Checkpoint, KeepsChangedWallMotionAndTheDraggedParticle) {
  const Scene scene = test::random_scene(3, 400, 5);
  WallMotion faster = *scene.walls.back().motion;
  faster.period = 0.03f;
  faster.phase = 1.0f;
  const auto drive = [&](Simulation& sim, int from, int to) {
    for (int s = from; s < to; ++s) {
      if (s == 10) sim.set_wall_motion(0, faster);
      if (s == 15) sim.drag_large(2, std::array<float, 2>{0.3f, 0.2f});
      sim.step();
    }
  };
  const SimulationOptions options{Mode::cpu, "", 2, true, SortMode::incremental};
  Simulation straight(scene, options);
  drive(straight, 0, 60);
  Simulation first(scene, options);
  drive(first, 0, 30);
  Simulation again(scene, options);
  again.restore(decode_checkpoint(encode_checkpoint(first.state(), first.scene_identity()), again.scene_identity(), "<b>"));
  drive(again, 30, 60);
  expect_same_state(straight, again, "walls changed, particle dragged");
}

double largest_body_offset(const std::vector<BodyRecord>& a, const std::vector<BodyRecord>& b) {
  double most = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    most = std::max(most, double(std::hypot(a[i].position[0] - b[i].position[0], a[i].position[1] - b[i].position[1])));
  return most;
}

// Bodies resting on the floor of a rocking tank and on each other: Box2D
// keeps contacts between them, with their warm-starting impulses.
Scene stacked_bodies() {
  return parse_scene(R"({
    "domain": {"min": [-0.7, -0.7], "max": [0.7, 0.7]},
    "gravity": [0, -9.81],
    "material": {"stiffness": 2e4, "restitution": 0.4, "friction": 0.2},
    "walls": [{"segments": [[-0.5, -0.4, 0.5, -0.4], [0.5, -0.4, 0.5, 0.4], [0.5, 0.4, -0.5, 0.4], [-0.5, 0.4, -0.5, -0.4]],
               "motion": {"pivot": [0, 0], "rotation_amplitude_deg": 10, "period": 1.0}}],
    "bodies": [
      {"shape": "box", "size": [0.2, 0.08], "position": [0.0, -0.36], "density": 500, "friction": 0.5},
      {"shape": "box", "size": [0.1, 0.1], "position": [0.02, -0.27], "density": 500, "friction": 0.5},
      {"shape": "circle", "radius": 0.04, "position": [-0.3, -0.36], "density": 800}
    ],
    "small": {"radius": 0.006, "density": 1000,
              "fills": [{"rect": [0.15, -0.39, 0.49, -0.3], "spacing": 0.0125, "jitter": 0.3}]},
    "large": {"density": 600, "fills": [{"rect": [0.16, -0.29, 0.48, -0.2], "count": 4, "radius": [0.015, 0.025]}]}
  })", "<stacked>");
}

double resumed_body_offset(const Scene& scene, int before, double seconds) {
  const SimulationOptions options{Mode::cpu, "", 2};
  Simulation straight(scene, options);
  const int after = int(std::ceil(seconds / double(straight.physics().dt)));
  test::run(straight, before + after);
  Simulation again = resumed(scene, options, options, before, after);
  EXPECT_EQ(again.steps_taken(), straight.steps_taken());
  return largest_body_offset(again.bodies(), straight.bodies());
}

// Box2D's contact cache (warm starting) and its joints' impulses are not
// kept: a new b2World gets the bodies' poses and velocities. Bodies that
// touch only particles and the motor-driven tank resume bit for bit; bodies
// resting on the floor and on each other drift, since their first resumed
// step solves their contacts from zero impulses. Measured here after
// 0.25 s: 0 m for the floating bodies, 5.6e-8 m for the stacked ones
// (docs/reliability.md). The bound, 10 um, is a four-thousandth of the
// smallest body's size (a 40 mm circle) and 180 times the drift measured.
TEST(Checkpoint, BodiesResumeWithinABoundOfTheStraightRun) {
  EXPECT_EQ(resumed_body_offset(test::tank_with_bodies(), 200, 0.25), 0.0);
  const double stacked = resumed_body_offset(stacked_bodies(), 300, 0.25);
  std::printf("stacked bodies, 0.25 s after resuming: largest offset %.3g m\n", stacked);
  EXPECT_LT(stacked, 1e-5);
}

// Damaged checkpoints, each refused with one line naming the file.
class CheckpointFormat : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = test::random_scene(5, 100, 3);
    Simulation sim(scene_, {Mode::reference, ""});
    test::run(sim, 5);
    good_ = encode_checkpoint(sim.state(), sim.scene_identity());
  }
  std::string refusal(const std::string& bytes, const Scene& scene) {
    // A file of this test's own: ctest runs the fixture's tests in parallel.
    const std::string path = ::testing::TempDir() + "hetsim_checkpoint_format_" +
                             ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".ck";
    std::ofstream(path, std::ios::binary) << bytes;
    Simulation sim(scene, {Mode::reference, ""});
    try {
      resume_from_checkpoint(sim, path);
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
      EXPECT_EQ(message.rfind(path, 0), 0u) << message;
      EXPECT_EQ(sim.steps_taken(), 0);
      return message;
    }
    ADD_FAILURE() << "accepted";
    return "";
  }
  Scene scene_;
  std::string good_;
};

TEST_F(CheckpointFormat, AGoodOneResumes) {
  const std::string path = ::testing::TempDir() + "hetsim_checkpoint_good.ck";
  std::ofstream(path, std::ios::binary) << good_;
  Simulation sim(scene_, {Mode::reference, ""});
  resume_from_checkpoint(sim, path);
  EXPECT_EQ(sim.steps_taken(), 5);
}

TEST_F(CheckpointFormat, RefusesAnotherVersion) {
  std::string bytes = good_;
  bytes[8] = char(kCheckpointVersion + 1);
  const std::string expected = "format version " + std::to_string(kCheckpointVersion + 1) + ", this hetsim reads version " +
                               std::to_string(kCheckpointVersion);
  EXPECT_NE(refusal(bytes, scene_).find(expected), std::string::npos);
}

TEST_F(CheckpointFormat, RefusesATruncatedOne) {
  EXPECT_NE(refusal(good_.substr(0, good_.size() - 7), scene_).find("truncated"), std::string::npos);
  EXPECT_NE(refusal(good_.substr(0, 20), scene_).find("truncated"), std::string::npos);
  EXPECT_NE(refusal("", scene_).find("not a hetsim checkpoint"), std::string::npos);
}

TEST_F(CheckpointFormat, RefusesACorruptedOne) {
  std::string bytes = good_;
  bytes[bytes.size() / 2] ^= 0x10;
  EXPECT_NE(refusal(bytes, scene_).find("corrupted (payload checksum"), std::string::npos);
  EXPECT_NE(refusal(bytes + "x", scene_).find("past its end"), std::string::npos);
}

TEST_F(CheckpointFormat, RefusesOneOfAnotherScene) {
  Scene other = scene_;
  other.small[0].x += 1e-3f;  // one particle moved
  EXPECT_NE(refusal(good_, other).find("belongs to another scene"), std::string::npos);
  Scene stiffer = scene_;
  stiffer.material.stiffness *= 2.0f;
  EXPECT_NE(refusal(good_, stiffer).find("belongs to another scene"), std::string::npos);
}

// --- the command line ---

using test::run_cli;
using CliRun = test::CliResult;

std::string temp(const std::string& name) { return ::testing::TempDir() + "hetsim_ckcli_" + name; }
std::string scene_file(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(CheckpointCli, ResumeContinuesToTheSameCsvInAnotherModeAndThreads) {
  const std::string s = scene_file("large_heavy.json"), ck = temp("a.ck"), a = temp("a.csv"), b = temp("b.csv");
  ASSERT_EQ(run_cli("run " + s + " --mode cpu --sort incremental --steps 80 --quiet --out " + a).status, 0);
  const CliRun first = run_cli("run " + s + " --mode hetero --sort incremental --steps 40 --quiet --checkpoint " + ck +
                           " --checkpoint-every 15");
  ASSERT_EQ(first.status, 0) << first.output;
  const CliRun second = run_cli("run " + s + " --mode cpu --threads 1 --steps 80 --quiet --resume " + ck + " --out " + b);
  ASSERT_EQ(second.status, 0) << second.output;
  EXPECT_EQ(slurp(a), slurp(b));
}

TEST(CheckpointCli, RefusesDamagedCheckpointsAndAnotherSceneInOneLine) {
  const std::string s = scene_file("head_on.json"), ck = temp("b.ck");
  ASSERT_EQ(run_cli("run " + s + " --mode reference --steps 10 --quiet --checkpoint " + ck).status, 0);
  const std::string good = slurp(ck);
  const auto refused = [&](const std::string& bytes, const std::string& scene, const std::string& expected) {
    const std::string bad = temp("bad.ck"), csv = temp("bad.csv");
    std::ofstream(bad, std::ios::binary) << bytes;
    std::filesystem::remove(csv);
    const CliRun r = run_cli("run " + scene + " --mode reference --steps 20 --quiet --resume " + bad + " --out " + csv);
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_NE(r.output.find(bad), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(csv));
  };
  std::string version = good, corrupt = good;
  version[8] = 9;
  corrupt[corrupt.size() - 3] ^= 1;
  refused(version, s, "format version 9");
  refused(good.substr(0, good.size() / 2), s, "truncated");
  refused(corrupt, s, "corrupted");
  // The same scene file name with other content.
  std::string text = slurp(s);
  const std::string changed = temp("head_on_changed.json");
  const std::size_t at = text.find("\"restitution\": 0.8");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 18, "\"restitution\": 0.7");
  std::ofstream(changed) << text;
  refused(good, changed, "belongs to another scene");
  const CliRun past = run_cli("run " + s + " --steps 5 --quiet --resume " + ck);
  EXPECT_EQ(past.status, 1);
  EXPECT_NE(past.output.find("past --steps 5"), std::string::npos) << past.output;
  EXPECT_EQ(run_cli("run " + s + " --checkpoint-every 5").status, 2);
  EXPECT_EQ(run_cli("run " + s + " --checkpoint " + ck + " --out " + ck).status, 2);
}

// SIGINT during a long run: the step finishes, --out, --report (status
// "interrupted") and the checkpoint are written, the exit status is 4, and
// resuming from the checkpoint gives the straight run's state.
TEST(CheckpointCli, SigintStopsCleanlyAndTheCheckpointResumes) {
  const std::string s = scene_file("large_heavy.json"), ck = temp("sig.ck"), out = temp("sig.csv"),
                    report = temp("sig.json");
  for (const std::string& f : {ck, out, report}) std::filesystem::remove(f);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    execl(HETSIM_CLI, HETSIM_CLI, "run", s.c_str(), "--mode", "cpu", "--steps", "100000000", "--quiet", "--checkpoint",
          ck.c_str(), "--checkpoint-every", "10", "--out", out.c_str(), "--report", report.c_str(), (char*)nullptr);
    _exit(127);
  }
  // The first checkpoint shows the run has started (bounded: 2 minutes).
  for (int i = 0; i < 1200 && !std::filesystem::exists(ck); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(std::filesystem::exists(ck));
  kill(child, SIGINT);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 4);
  const nlohmann::json r = nlohmann::json::parse(slurp(report));
  EXPECT_EQ(r["status"], "interrupted");
  const long long steps = r["steps"].get<long long>();
  EXPECT_GE(steps, 10);
  ASSERT_TRUE(std::filesystem::exists(out));
  // The checkpoint holds the state at `steps`: resumed for 20 more, it
  // matches a straight run of steps + 20; and --out is the state at `steps`.
  const std::string straight = temp("sig_straight.csv"), at_stop = temp("sig_at_stop.csv"), resumed_csv = temp("sig_resumed.csv");
  ASSERT_EQ(run_cli("run " + s + " --mode cpu --quiet --steps " + std::to_string(steps) + " --out " + at_stop).status, 0);
  EXPECT_EQ(slurp(at_stop), slurp(out));
  ASSERT_EQ(run_cli("run " + s + " --mode cpu --quiet --steps " + std::to_string(steps + 20) + " --out " + straight).status, 0);
  const CliRun resumed_run =
      run_cli("run " + s + " --mode reference --quiet --steps " + std::to_string(steps + 20) + " --resume " + ck + " --out " + resumed_csv);
  ASSERT_EQ(resumed_run.status, 0) << resumed_run.output;
  EXPECT_EQ(slurp(resumed_csv), slurp(straight));
}

}  // namespace
}  // namespace hetsim
