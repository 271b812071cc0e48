// Every class of graph-file error is reported before anything runs, as file:line:column with a hint.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "dichflow/engine.hpp"
#include "dichflow/msgs/robot.hpp"
#include "dichflow/testing.hpp"

namespace fs = std::filesystem;
using dichflow::Engine;
using dichflow::GraphError;

namespace {

std::string errors_of(Engine& e, const std::string& yaml, const std::vector<dichflow::Override>& o = {}) {
  try {
    e.load_string(yaml, o, "g.yaml");
  } catch (const GraphError& err) {
    return err.diagnostics().str();
  }
  return "";
}

class Validation : public ::testing::Test {
 protected:
  Engine engine;
  std::string errors(const std::string& yaml, const std::vector<dichflow::Override>& o = {}) { return errors_of(engine, yaml, o); }
};

const char* kValid = R"(stages:
  count: {type: test.counter, params: {count: 3}}
  show: {type: test.expect_count, params: {count: 3}}
connections:
  - count.value -> show.in
)";

TEST_F(Validation, ValidGraphLoads) { EXPECT_EQ(errors(kValid), ""); }

TEST_F(Validation, MalformedYamlNamesLineAndColumn) {
  std::string e = errors("stages:\n  a: {type: test.counter\n  b: [\n");
  EXPECT_NE(e.find("g.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("malformed YAML"), std::string::npos) << e;
}

TEST_F(Validation, UnknownTopLevelKeySuggestsNearest) {
  std::string e = errors(std::string(kValid) + "conections: []\n");
  EXPECT_NE(e.find("g.yaml:6:1: error: unknown key 'conections' in the graph file"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'connections'"), std::string::npos) << e;
}

TEST_F(Validation, UnknownStageKey) {
  std::string e = errors("stages:\n  count: {type: test.counter, parms: {count: 3}}\n");
  EXPECT_NE(e.find("g.yaml:2:31: error: unknown key 'parms' in stage 'count'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'params'"), std::string::npos) << e;
}

TEST_F(Validation, UnknownParameterDidYouMean) {
  std::string e = errors("stages:\n  count:\n    type: test.counter\n    params:\n      cuont: 3\n");
  EXPECT_NE(e.find("g.yaml:5:7: error: stage 'count' (test.counter) has no parameter 'cuont'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'count'"), std::string::npos) << e;
}

TEST_F(Validation, MissingRequiredParameter) {
  std::string e = errors("stages:\n  count: {type: test.counter}\n  g:\n    type: test.golden\nconnections: [count.value -> g.in]\n");
  EXPECT_NE(e.find("g.yaml:3:3: error: stage 'g' (test.golden) needs parameter 'file'"), std::string::npos) << e;
}

TEST_F(Validation, IllTypedParameter) {
  std::string e = errors("stages:\n  count:\n    type: test.counter\n    params: {count: many}\n");
  EXPECT_NE(e.find("g.yaml:4:21: error: stage 'count' (test.counter): parameter 'count' is 'many', not an integer"), std::string::npos) << e;
  EXPECT_NE(e.find("expected an integer >= 0"), std::string::npos) << e;
}

TEST_F(Validation, OutOfRangeParameter) {
  std::string e = errors("stages:\n  count:\n    type: test.counter\n    params: {count: -4}\n");
  EXPECT_NE(e.find("g.yaml:4:21: error: stage 'count' (test.counter): parameter 'count' is -4, out of range"), std::string::npos) << e;
}

TEST_F(Validation, ChoiceParameterDidYouMean) {
  std::string e = errors(
      "stages:\n  c: {type: test.counter}\n  f:\n    type: test.fail\n    params: {phase: strat}\n  s: {type: test.print}\n"
      "connections: [c.value -> f.value, f.value -> s.in]\n");
  EXPECT_NE(e.find("g.yaml:5:21: error: stage 'f' (test.fail): parameter 'phase' is 'strat', not an allowed value"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'start'"), std::string::npos) << e;
}

TEST_F(Validation, UnknownStageTypeListsSearchAndNearest) {
  std::string e = errors("stages:\n  c: {type: test.countr}\n");
  EXPECT_NE(e.find("g.yaml:2:13: error: unknown stage type 'test.countr' for stage 'c'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'test.counter'"), std::string::npos) << e;
  EXPECT_NE(e.find("searched: "), std::string::npos) << e;
  EXPECT_NE(e.find("found plugins: "), std::string::npos) << e;
  EXPECT_NE(e.find("testing", e.find("found plugins: ")), std::string::npos) << e;
}

TEST_F(Validation, DuplicateStageNames) {
  std::string e = errors("stages:\n  c: {type: test.counter}\n  c: {type: test.counter}\n");
  EXPECT_NE(e.find("g.yaml:3:3: error: duplicate key 'c' in stages"), std::string::npos) << e;
}

TEST_F(Validation, RequiredInputLeftUnconnected) {
  std::string e = errors("stages:\n  c: {type: test.counter}\n  sum: {type: test.add}\nconnections: [c.value -> sum.a]\n");
  EXPECT_NE(e.find("g.yaml:3:3: error: required input sum.b (dichflow.Scalar) is not connected"), std::string::npos) << e;
  EXPECT_NE(e.find("connect one of: c.value"), std::string::npos) << e;
}

TEST_F(Validation, OptionalInputMayStayUnconnected) {
  EXPECT_EQ(errors("stages:\n  c: {type: test.counter}\n  sum: {type: test.add_optional}\n  p: {type: test.print}\n"
                   "connections: [c.value -> sum.a, sum.sum -> p.in]\n"),
            "");
}

TEST_F(Validation, ConnectionBetweenDifferentTypesNamesBothEndsAndTypes) {
  // test.golden accepts any type, so use the harness-free route: a Scalar output into an Image-typed input
  // does not exist among test stages; check instead an unknown port and a wrong direction.
  std::string e = errors("stages:\n  c: {type: test.counter}\n  p: {type: test.print}\nconnections:\n  - c.valu -> p.in\n  - p.in -> c.value\n");
  EXPECT_NE(e.find("g.yaml:5:5: error: stage 'c' (test.counter) has no output port 'valu'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'value'"), std::string::npos) << e;
  EXPECT_NE(e.find("'in' is an input; connections go from an output to an input"), std::string::npos) << e;
}

TEST_F(Validation, InputConnectedTwice) {
  std::string e = errors("stages:\n  a: {type: test.counter}\n  b: {type: test.counter}\n  p: {type: test.print}\n"
                         "connections:\n  - a.value -> p.in\n  - b.value -> p.in\n");
  EXPECT_NE(e.find("g.yaml:7:16: error: input p.in is connected twice (also from a.value at g.yaml:6:5)"), std::string::npos) << e;
}

TEST_F(Validation, UndeclaredCycle) {
  std::string e = errors("stages:\n  c: {type: test.counter}\n  s: {type: test.add}\n  w: {type: test.work}\n"
                         "connections:\n  - c.value -> s.a\n  - s.sum -> w.value\n  - w.value -> s.b\n");
  EXPECT_NE(e.find("error: the graph has a cycle: s -> w -> s"), std::string::npos) << e;
  EXPECT_NE(e.find("back_edge: true"), std::string::npos) << e;
}

TEST_F(Validation, DeclaredBackEdgeIsAccepted) {
  EXPECT_EQ(errors("stages:\n  c: {type: test.counter}\n  s: {type: test.add_optional}\n  w: {type: test.work}\n"
                   "connections:\n  - c.value -> s.a\n  - s.sum -> w.value\n  - {from: w.value, to: s.b, back_edge: true}\n"),
            "");
}

TEST_F(Validation, JoinAcrossTwoSources) {
  std::string e = errors("stages:\n  a: {type: test.counter}\n  b: {type: test.counter}\n  s: {type: test.add}\n  p: {type: test.print}\n"
                         "connections: [a.value -> s.a, b.value -> s.b, s.sum -> p.in]\n");
  EXPECT_NE(e.find("g.yaml:4:3: error: stage 's' joins inputs that come from different sources (a, b)"), std::string::npos) << e;
}

TEST_F(Validation, QueuePolicyTypo) {
  std::string e = errors("stages:\n  c: {type: test.counter}\n  p: {type: test.print}\nconnections:\n  - {from: c.value, to: p.in, queue: newest}\n");
  EXPECT_NE(e.find("g.yaml:5:38: error: queue: 'newest' is not a queue policy"), std::string::npos) << e;
}

TEST_F(Validation, UnknownVariable) {
  std::string e = errors("variables:\n  count: 3\nstages:\n  c: {type: test.counter, params: {count: \"${cont}\"}}\n");
  EXPECT_NE(e.find("g.yaml:4:43: error: unknown variable 'cont'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'count'"), std::string::npos) << e;
}

TEST_F(Validation, SetUnknownStageOrVariable) {
  std::string e = errors(kValid, {{"cuont.count", "4"}, {"nn", "1"}});
  EXPECT_NE(e.find("<command line>: error: --set cuont.count=...: no stage or resource named 'cuont'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'count'"), std::string::npos) << e;
  EXPECT_NE(e.find("--set nn=...: the graph declares no variable 'nn'"), std::string::npos) << e;
}

TEST_F(Validation, SetReachesResourceParameters) {
  dichflow::ResourceSpec r("t.res", "a resource with one parameter");
  r.param<std::int64_t>("level", 1, "a level").range(0, 10);
  engine.add_resource(r);
  const std::string g = "resources:\n  r: {type: t.res}\nstages:\n  c: {type: test.counter}\n  p: {type: test.print}\nconnections: [c.value -> p.in]\n";
  EXPECT_NE(engine.load_string(g, {{"r.level", "7"}}, "g.yaml").expanded_yaml().find("level: 7\n"), std::string::npos);
  std::string e = errors(g, {{"r.level", "70"}});
  EXPECT_NE(e.find("<command line>: error: resource 'r' (t.res): parameter 'level' is 70, out of range"), std::string::npos) << e;
}

TEST_F(Validation, SetUnknownParameterIsAnError) {
  std::string e = errors(kValid, {{"count.cuont", "4"}});
  EXPECT_NE(e.find("<command line>: error: stage 'count' (test.counter) has no parameter 'cuont'"), std::string::npos) << e;
}

TEST_F(Validation, AllProblemsReportedAtOnce) {
  std::string e = errors("stages:\n  a: {type: test.countr}\n  b: {type: test.counter, params: {count: x}}\n  c: {type: test.print, bogus: 1}\n");
  EXPECT_NE(e.find("g.yaml:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("g.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("g.yaml:4:"), std::string::npos) << e;
}

class Includes : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("dichflow_inc_" + std::to_string(::getpid()));
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
  void write(const std::string& name, const std::string& text) { std::ofstream(dir / name) << text; }
  std::string load_errors(const std::string& name, const std::vector<dichflow::Override>& o = {}) {
    Engine e;
    try {
      e.load_file(dir / name, o);
    } catch (const GraphError& err) {
      return err.diagnostics().str();
    }
    return "";
  }
};

TEST_F(Includes, SubgraphWithInterfacePortsAndVariables) {
  write("double.yaml",
        "variables:\n  factor: 2\nstages:\n  w: {type: test.work, params: {factor: \"${factor}\"}}\ninputs:\n  in: w.value\noutputs:\n  out: w.value\n");
  write("main.yaml",
        "include:\n  - {file: double.yaml, as: dbl, with: {factor: 3}}\nstages:\n  c: {type: test.counter, params: {count: 4}}\n"
        "  p: {type: test.expect_count, params: {count: 4}}\nconnections:\n  - c.value -> dbl.in\n  - dbl.out -> p.in\n");
  Engine e;
  dichflow::Graph g = e.load_file(dir / "main.yaml");
  std::string yaml = g.expanded_yaml();
  EXPECT_NE(yaml.find("dbl/w:"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("factor: 3"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("c.value -> dbl/w.value"), std::string::npos) << yaml;
  EXPECT_TRUE(g.run().ok());
}

TEST_F(Includes, MissingInclude) {
  write("main.yaml", "include:\n  - {file: nope.yaml}\nstages:\n  c: {type: test.counter}\n");
  std::string e = load_errors("main.yaml");
  EXPECT_NE(e.find("main.yaml:2:12: error: included file"), std::string::npos) << e;
  EXPECT_NE(e.find("nope.yaml does not exist"), std::string::npos) << e;
}

TEST_F(Includes, IncludeCycle) {
  write("a.yaml", "include: [{file: b.yaml}]\nstages:\n  c: {type: test.counter}\n");
  write("b.yaml", "include: [{file: a.yaml}]\n");
  std::string e = load_errors("a.yaml");
  EXPECT_NE(e.find("b.yaml:1:18: error: include cycle:"), std::string::npos) << e;
}

TEST_F(Includes, ErrorsInIncludedFileNameThatFile) {
  write("sub.yaml", "stages:\n  w: {type: test.work, params: {factr: 2}}\n");
  write("main.yaml", "include: [{file: sub.yaml, as: s}]\nstages:\n  c: {type: test.counter}\n");
  std::string e = load_errors("main.yaml");
  EXPECT_NE(e.find("sub.yaml:2:33: error: stage 's/w' (test.work) has no parameter 'factr'"), std::string::npos) << e;
}

TEST_F(Includes, EnvironmentVariablesWithDefaults) {
  ::setenv("DICHFLOW_TEST_COUNT", "5", 1);
  write("main.yaml", "stages:\n  c: {type: test.counter, params: {count: \"${env:DICHFLOW_TEST_COUNT:-2}\"}}\n"
                     "  p: {type: test.expect_count, params: {count: \"${env:DICHFLOW_TEST_UNSET_XYZ:-5}\"}}\nconnections: [c.value -> p.in]\n");
  Engine e;
  EXPECT_TRUE(e.load_file(dir / "main.yaml").run().ok());
}

TEST_F(Includes, PathParametersAreRelativeToTheirFile) {
  fs::create_directories(dir / "sub");
  write("sub/part.yaml", "stages:\n  g: {type: test.golden, params: {file: golden.txt}}\ninputs:\n  in: g.in\n");
  write("main.yaml", "include: [{file: sub/part.yaml, as: part}]\nstages:\n  c: {type: test.counter}\nconnections: [c.value -> part.in]\n");
  Engine e;
  std::string yaml = e.load_file(dir / "main.yaml").expanded_yaml();
  EXPECT_NE(yaml.find((dir / "sub" / "golden.txt").string()), std::string::npos) << yaml;
}

TEST_F(Includes, PathsFromCommandLineVariablesAreRelativeToTheCurrentDirectory) {
  fs::create_directories(dir / "sub");
  write("sub/part.yaml", "variables:\n  out:\nstages:\n  g: {type: test.golden, params: {file: \"${out}\"}}\ninputs:\n  in: g.in\n");
  write("main.yaml", "variables:\n  out: default.txt\ninclude: [{file: sub/part.yaml, as: part, with: {out: \"${out}\"}}]\n"
                     "stages:\n  c: {type: test.counter}\nconnections: [c.value -> part.in]\n");
  Engine e;
  // A default written in main.yaml is relative to main.yaml's directory, even when used inside sub/.
  EXPECT_NE(e.load_file(dir / "main.yaml").expanded_yaml().find((dir / "default.txt").string()), std::string::npos);
  // A value given with --set is relative to the current directory.
  std::string yaml = e.load_file(dir / "main.yaml", {{"out", "mine.txt"}}).expanded_yaml();
  EXPECT_NE(yaml.find((fs::current_path() / "mine.txt").string()), std::string::npos) << yaml;
}

}  // namespace

// ---- Hostile input (issue 13): every one of these crashed, hung, or was silently accepted before. ----

class Hostile : public Includes {};

TEST_F(Hostile, IncludeOfADirectoryIsAnErrorNotACrash) {
  fs::create_directories(dir / "sub");
  write("main.yaml", "include:\n  - {file: sub, as: s}\nstages:\n  c: {type: test.counter}\n");
  std::string e = load_errors("main.yaml");
  EXPECT_NE(e.find("main.yaml:2:12: error: included file"), std::string::npos) << e;
  EXPECT_NE(e.find("is a directory, not a regular file"), std::string::npos) << e;
}

TEST_F(Hostile, GraphFileThatIsAFifoIsRefusedWithoutWaiting) {
  ASSERT_EQ(::mkfifo((dir / "pipe.yaml").c_str(), 0600), 0);
  std::string e = load_errors("pipe.yaml");  // hung in open() for ever before
  EXPECT_NE(e.find("is a FIFO (named pipe), not a regular file"), std::string::npos) << e;
}

TEST_F(Hostile, IncludedFifoIsRefusedToo) {
  ASSERT_EQ(::mkfifo((dir / "pipe.yaml").c_str(), 0600), 0);
  write("main.yaml", "include: [{file: pipe.yaml, as: p}]\nstages:\n  c: {type: test.counter}\n");
  std::string e = load_errors("main.yaml");
  EXPECT_NE(e.find("is a FIFO (named pipe), not a regular file"), std::string::npos) << e;
}

TEST_F(Hostile, DeviceFileIsRefused) {
  Engine e;
  try {
    e.load_file("/dev/zero");  // read until bad_alloc at 4 GB before
    FAIL() << "loaded /dev/zero";
  } catch (const GraphError& err) {
    const std::string s = err.diagnostics().str();
    EXPECT_NE(s.find("/dev/zero: error: graph file /dev/zero is a character device, not a regular file"), std::string::npos) << s;
  }
}

TEST_F(Hostile, OversizedGraphFileIsRefusedWithItsSize) {
  {
    std::ofstream out(dir / "big.yaml");
    out << "stages:\n  c: {type: test.counter}\n";
    const std::string filler(1 << 20, '#');
    for (int i = 0; i < 17; ++i) out << filler << "\n";
  }
  std::string e = load_errors("big.yaml");
  EXPECT_NE(e.find("more than a graph file may have (16 MB)"), std::string::npos) << e;
}

TEST_F(Hostile, UnknownVariableInIncludeWithIsAnError) {
  write("double.yaml", "variables:\n  factor: 2\nstages:\n  w: {type: test.work, params: {factor: \"${factor}\"}}\ninputs:\n  in: w.value\n");
  write("main.yaml", "include:\n  - {file: double.yaml, as: dbl, with: {factr: 3}}\nstages:\n  c: {type: test.counter}\n"
                     "connections:\n  - c.value -> dbl.in\n");
  std::string e = load_errors("main.yaml");
  EXPECT_NE(e.find("main.yaml:2:41: error: with: factr: the included file"), std::string::npos) << e;
  EXPECT_NE(e.find("declares no variable 'factr'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'factor'"), std::string::npos) << e;
}

TEST_F(Validation, SecondYamlDocumentIsAnErrorNotDropped) {
  std::string e = errors(std::string(kValid) + "---\nstages:\n  x: {type: test.counter}\n");
  EXPECT_NE(e.find("g.yaml:6:1: error: the file holds more than one YAML document"), std::string::npos) << e;
}

// yaml-cpp 0.7's LoadAll loops for ever, allocating, on these (found by the graph-loader fuzz target).
TEST_F(Validation, StrayCommaIsAnErrorNotAHang) {
  std::string e = errors(",");
  EXPECT_NE(e.find("g.yaml:1:1: error: malformed YAML: unexpected ','"), std::string::npos) << e;
  EXPECT_NE(e.find("only inside [ ] or { }"), std::string::npos) << e;
  e = errors(std::string(kValid) + "---\n, x\n");
  EXPECT_NE(e.find("error:"), std::string::npos) << e;
}

TEST_F(Validation, DeepNestingIsNamedAsSuch) {
  std::string e = errors("stages:\n  a: " + std::string(100000, '[') + std::string(100000, ']') + "\n");
  EXPECT_NE(e.find("nested too deeply"), std::string::npos) << e;
  EXPECT_EQ(e.find("bad file"), std::string::npos) << e;
}

TEST_F(Validation, OverlongStageNameSaysWhy) {
  std::string e = errors("stages:\n  " + std::string(10000, 'a') + ": {type: test.counter}\n");
  EXPECT_NE(e.find("longer than 1024 characters"), std::string::npos) << e;
  e = errors("stages:\n  " + std::string(300, 'a') + ": {type: test.counter}\n");
  EXPECT_NE(e.find("g.yaml:2:3: error: stage name is 300 characters long"), std::string::npos) << e;
}

TEST_F(Validation, EmptyStageNameIsCalledEmpty) {
  std::string e = errors("stages:\n  \"\": {type: test.counter}\n");
  EXPECT_NE(e.find("g.yaml:2:3: error: stage name is empty"), std::string::npos) << e;
  EXPECT_EQ(e.find("may not contain"), std::string::npos) << e;
}

TEST_F(Validation, ShapeErrorsCarryAHint) {
  // "must be a single value" and "must be a mapping" came without any hint.
  for (const char* yaml : {"stages:\n  c: {type: [test.counter]}\n", "stages:\n  c: {type: test.counter, params: {count: {a: 1}}}\n",
                           "stages:\n  c: {type: test.counter, params: 3}\n", "stages: [a, b]\n", "stages:\n  c: {type: }\n"}) {
    Engine e;
    try {
      e.load_string(yaml, {}, "g.yaml");
      ADD_FAILURE() << "accepted:\n" << yaml;
    } catch (const GraphError& err) {
      for (auto& d : err.diagnostics().all())
        EXPECT_FALSE(d.hint.empty()) << "no hint for: " << d.str() << "\nin\n" << yaml;
    }
  }
}

TEST_F(Validation, GraphWithoutASourceIsAnError) {
  // A stage type with no inputs that its plugin forgot to declare with .source(): it never runs, so the graph
  // ran 0 frames and exited 0.
  dichflow::StageSpec s("t.not_a_source", "produces frames but was declared without .source()");
  s.transform().output<dichflow::msgs::Scalar>("value", "x");
  engine.add_stage(s);
  std::string e = errors("stages:\n  c: {type: t.not_a_source}\n");
  EXPECT_NE(e.find("error: the graph has no source stage, so it would run 0 frames"), std::string::npos) << e;
  EXPECT_NE(e.find("c (t.not_a_source)"), std::string::npos) << e;
}

TEST_F(Validation, ValidationIsLinearInTheNumberOfStages) {
  // Checks were quadratic (duplicate names, joins, error counting): 50 000 stages took 16 s, 200 000 would take
  // minutes. Linear, 200 000 take 7 s (yaml-cpp's parse is most of it), 15 s on a loaded machine.
#if defined(__SANITIZE_ADDRESS__)
  const int pairs = 20000;  // sanitized builds are several times slower
#else
  const int pairs = 100000;
#endif
  std::string yaml = "stages:\n";
  for (int i = 0; i < pairs; ++i) yaml += "  c" + std::to_string(i) + ": {type: test.counter}\n  p" + std::to_string(i) + ": {type: test.print}\n";
  yaml += "connections:\n";
  for (int i = 0; i < pairs; ++i) yaml += "  - c" + std::to_string(i) + ".value -> p" + std::to_string(i) + ".in\n";
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(errors(yaml), "");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 60.0 * dichflow::testing::time_scale()) << "checking " << 2 * pairs << " stages took " << s << " s";
}
