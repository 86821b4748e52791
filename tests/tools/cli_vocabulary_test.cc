// The command-line vocabulary of docs/cli.md, checked over every tool's
// --help (tools/mvg_*.cc; mvg-model's subcommands too): each flag is in the
// table and given to that tool there, aliases are the documented ones, the
// spellings the vocabulary retired are no flag's primary name, --threads
// defaults to 0, and every help has a description and examples whose flags
// exist.
#include <dirent.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace mvg {
namespace {

const char* const kDocs = MVG_SOURCE_DIR "/docs/cli.md";

// Retired by issue #10: none may be a primary name again, in any tool (the
// table's --size alias of mvg-render --image-size stays legal as an alias).
const std::set<std::string> kRetired = {"--poses", "--camera", "--size", "--elevation", "--max-half-fov",
                                        "--blur", "--noise", "--outlier-threshold", "--max-reproj-error-px"};

struct Row {
  std::set<std::string> tools;    // "render", ...; every tool for "all".
  std::set<std::string> aliases;  // "-q", "--size", ...
};

struct OptionLine {
  std::string primary;               // The first long name ("--threads"), else the first name.
  std::vector<std::string> aliases;  // The other names on the line.
  std::string line;
};

struct ToolHelp {
  std::string tool;  // "render"; "model stats" for a subcommand.
  std::string text;
  std::vector<OptionLine> options;
};

// Tool names from tools/mvg_NAME.cc.
std::vector<std::string> Tools() {
  std::vector<std::string> tools;
  DIR* dir = opendir(MVG_SOURCE_DIR "/tools");
  if (dir == nullptr) return tools;
  while (const dirent* entry = readdir(dir)) {
    const std::string name = entry->d_name;
    if (name.rfind("mvg_", 0) == 0 && name.size() > 7 && name.substr(name.size() - 3) == ".cc") {
      tools.push_back(name.substr(4, name.size() - 7));
    }
  }
  closedir(dir);
  std::sort(tools.begin(), tools.end());
  return tools;
}

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::string part;
  std::stringstream stream(text);
  while (std::getline(stream, part, separator)) parts.push_back(part);
  return parts;
}

std::string Trim(const std::string& text) {
  const size_t begin = text.find_first_not_of(" \t`");
  if (begin == std::string::npos) return "";
  const size_t end = text.find_last_not_of(" \t`");
  return text.substr(begin, end - begin + 1);
}

// Every `-x` / `--name` in a cell.
std::vector<std::string> Flags(const std::string& text) {
  static const std::regex flag(R"((^|[\s,`(])(--?[a-z][-a-z0-9]*))");
  std::vector<std::string> flags;
  for (std::sregex_iterator it(text.begin(), text.end(), flag), end; it != end; ++it) flags.push_back((*it)[2]);
  return flags;
}

// The "## Flags" table of docs/cli.md: | `--flag` | meaning | unit | tools | aliases |.
std::map<std::string, Row> ReadVocabulary(const std::vector<std::string>& all_tools) {
  std::map<std::string, Row> rows;
  bool in_table = false;
  for (const std::string& line : Split(test::ReadFile(kDocs), '\n')) {
    if (line.rfind("## ", 0) == 0) in_table = line == "## Flags";
    if (!in_table || line.rfind("| `-", 0) != 0) continue;
    const std::vector<std::string> cells = Split(line, '|');
    EXPECT_GE(cells.size(), 6u) << line;
    if (cells.size() < 6) continue;
    const std::string flag = Trim(cells[1]);
    EXPECT_EQ(rows.count(flag), 0u) << "twice in docs/cli.md: " << flag;
    Row& row = rows[flag];
    for (const std::string& tool : Split(cells[4], ',')) {
      if (Trim(tool) == "all") row.tools.insert(all_tools.begin(), all_tools.end());
      else if (!Trim(tool).empty()) row.tools.insert(Trim(tool));
    }
    for (const std::string& alias : Flags(cells[5])) row.aliases.insert(alias);
  }
  return rows;
}

// The option lines of a CLI11 help ("  -q,--quiet   Print ...",
// "  --image-size,--size TEXT=640x480").
std::vector<OptionLine> ParseOptions(const std::string& help) {
  static const std::regex option(R"(^  (-{1,2}[A-Za-z][-A-Za-z0-9]*(,-{1,2}[A-Za-z][-A-Za-z0-9]*)*)( |$))");
  std::vector<OptionLine> options;
  bool in_options = false;
  for (const std::string& line : Split(help, '\n')) {
    if (line == "Options:") in_options = true;
    else if (line.empty()) in_options = false;
    std::smatch m;
    if (!in_options || !std::regex_search(line, m, option)) continue;
    OptionLine parsed;
    parsed.line = line;
    const std::vector<std::string> names = Split(m[1], ',');
    for (const std::string& name : names) {
      if (parsed.primary.empty() && name.rfind("--", 0) == 0) parsed.primary = name;
    }
    if (parsed.primary.empty()) parsed.primary = names[0];
    for (const std::string& name : names) {
      if (name != parsed.primary) parsed.aliases.push_back(name);
    }
    options.push_back(parsed);
  }
  return options;
}

// The subcommand names listed in a help.
std::vector<std::string> ParseSubcommands(const std::string& help) {
  std::vector<std::string> names;
  bool in_list = false;
  for (const std::string& line : Split(help, '\n')) {
    if (line == "Subcommands:") {
      in_list = true;
      continue;
    }
    if (line.empty() || line[0] != ' ') in_list = false;
    if (in_list && line.size() > 2 && line[2] != ' ') names.push_back(line.substr(2, line.find(' ', 2) - 2));
  }
  return names;
}

ToolHelp RunHelp(const std::string& tool, const std::string& subcommand = "") {
  const std::string command = test::ToolPath(tool) + (subcommand.empty() ? "" : " " + subcommand) + " --help";
  const test::CommandResult result = test::RunCommand(command);
  EXPECT_EQ(result.exit_code, 0) << command << "\n" << result.err;
  ToolHelp help;
  help.tool = subcommand.empty() ? tool : tool + " " + subcommand;
  help.text = result.out;
  help.options = ParseOptions(result.out);
  return help;
}

class CliVocabulary : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tools_ = Tools();
    vocabulary_ = ReadVocabulary(tools_);
    for (const std::string& tool : tools_) {
      helps_.push_back(RunHelp(tool));
      for (const std::string& subcommand : ParseSubcommands(helps_.back().text)) {
        helps_.push_back(RunHelp(tool, subcommand));
      }
    }
  }
  static std::string ToolOf(const ToolHelp& help) { return help.tool.substr(0, help.tool.find(' ')); }

  static std::vector<std::string> tools_;
  static std::map<std::string, Row> vocabulary_;
  static std::vector<ToolHelp> helps_;
};

std::vector<std::string> CliVocabulary::tools_;
std::map<std::string, Row> CliVocabulary::vocabulary_;
std::vector<ToolHelp> CliVocabulary::helps_;

TEST_F(CliVocabulary, FindsEveryToolAndTheTable) {
  for (const std::string tool : {"model", "render", "calibrate", "essential", "pnp", "triangulate"}) {
    EXPECT_NE(std::find(tools_.begin(), tools_.end(), tool), tools_.end()) << tool;
  }
  EXPECT_GT(vocabulary_.size(), 40u) << kDocs;
  for (const ToolHelp& help : helps_) EXPECT_GE(help.options.size(), 2u) << help.tool << "\n" << help.text;
}

TEST_F(CliVocabulary, EveryFlagIsInTheTableForItsTool) {
  for (const ToolHelp& help : helps_) {
    const std::string tool = ToolOf(help);
    for (const OptionLine& option : help.options) {
      const auto row = vocabulary_.find(option.primary);
      if (row == vocabulary_.end()) {
        ADD_FAILURE() << "mvg-" << help.tool << ": " << option.primary << " is not in docs/cli.md's table\n"
                      << option.line;
        continue;
      }
      EXPECT_EQ(row->second.tools.count(tool), 1u)
          << "mvg-" << help.tool << ": docs/cli.md does not give " << option.primary << " to " << tool
          << " (a flag means one thing everywhere)\n" << option.line;
      for (const std::string& alias : option.aliases) {
        EXPECT_EQ(row->second.aliases.count(alias), 1u)
            << "mvg-" << help.tool << ": alias " << alias << " of " << option.primary << " is not in docs/cli.md";
      }
    }
  }
}

TEST_F(CliVocabulary, EveryTableRowIsUsedByTheToolsItNames) {
  std::map<std::string, std::set<std::string>> used;  // flag -> tools
  for (const ToolHelp& help : helps_) {
    for (const OptionLine& option : help.options) used[option.primary].insert(ToolOf(help));
  }
  for (const auto& [flag, row] : vocabulary_) {
    for (const std::string& tool : row.tools) {
      EXPECT_EQ(used[flag].count(tool), 1u) << "docs/cli.md gives " << flag << " to " << tool << ", whose --help has no "
                                            << flag;
    }
  }
}

TEST_F(CliVocabulary, RetiredSpellingsAreNoPrimaryName) {
  for (const ToolHelp& help : helps_) {
    for (const OptionLine& option : help.options) {
      EXPECT_EQ(kRetired.count(option.primary), 0u) << "mvg-" << help.tool << ": retired " << option.primary;
      // A camera model is --camera-model; --model is a reconstruction folder.
      if (option.primary == "--model") {
        EXPECT_EQ(option.line.find("amera model"), std::string::npos) << "mvg-" << help.tool << ": " << option.line;
      }
    }
    EXPECT_EQ(help.text.find("W,H"), std::string::npos) << "mvg-" << help.tool << ": sizes are WxH";
  }
}

TEST_F(CliVocabulary, ThreadsDefaultsToEveryCore) {
  static const std::regex zero(R"(^  --threads [^=]*=0( |$))");
  size_t num_with_threads = 0;
  for (const ToolHelp& help : helps_) {
    for (const OptionLine& option : help.options) {
      if (option.primary != "--threads") continue;
      ++num_with_threads;
      EXPECT_TRUE(std::regex_search(option.line, zero)) << "mvg-" << help.tool << ": " << option.line;
    }
  }
  EXPECT_GE(num_with_threads, 5u);
}

TEST_F(CliVocabulary, EveryHelpHasADescriptionAndExamplesThatUseRealFlags) {
  std::map<std::string, std::set<std::string>> flags_of;  // tool -> every name it accepts
  for (const ToolHelp& help : helps_) {
    for (const OptionLine& option : help.options) {
      flags_of[ToolOf(help)].insert(option.primary);
      flags_of[ToolOf(help)].insert(option.aliases.begin(), option.aliases.end());
    }
  }
  for (const ToolHelp& help : helps_) {
    // A description paragraph before "Usage:".
    EXPECT_GT(help.text.find("Usage:"), 40u) << "mvg-" << help.tool << " has no description\n" << help.text;
    const size_t examples = help.text.find("Examples:\n");
    ASSERT_NE(examples, std::string::npos) << "mvg-" << help.tool << " has no examples\n" << help.text;
    // Each example is a line "  mvg-TOOL ..." with "\"-continued lines.
    std::string tool;
    bool continued = false;
    size_t num_examples = 0;
    for (const std::string& line : Split(help.text.substr(examples), '\n')) {
      if (line.rfind("  mvg-", 0) == 0) {
        tool = line.substr(6, line.find(' ', 6) - 6);
        ++num_examples;
      } else if (!continued) {
        continue;
      }
      const std::string command = line.substr(0, line.find('#'));
      continued = !command.empty() && command.find_last_not_of(' ') != std::string::npos &&
                  (command[command.find_last_not_of(' ')] == '\\' || command.find("&&") != std::string::npos);
      for (const std::string& flag : Flags(command)) {
        EXPECT_EQ(flags_of[tool].count(flag), 1u)
            << "mvg-" << help.tool << "'s example uses " << flag << ", which mvg-" << tool << " does not have:\n"
            << line;
      }
    }
    EXPECT_GE(num_examples, 1u) << "mvg-" << help.tool << "\n" << help.text;
  }
}

}  // namespace
}  // namespace mvg
