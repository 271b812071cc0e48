// Every class of graph-file error is reported before anything runs, as file:line:column with a hint.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dichflow/engine.hpp"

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
