#include "shader_diagnostics.hpp"

#include <algorithm>
#include <cctype>
#include <regex>
#include <sstream>

#include <glslang/Include/intermediate.h>
#include <glslang/MachineIndependent/localintermediate.h>

namespace vkvol {

namespace {

constexpr const char* kSeeDocs = " (docs/job-format.md, \"User volume functions\")";

std::string trim_right(std::string text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  return text;
}

// "file:line: message" split at the first ":DIGITS: "; false when the text has no location.
bool split_location(const std::string& text, ShaderError& error) {
  for (std::size_t colon = text.find(':'); colon != std::string::npos;
       colon = text.find(':', colon + 1)) {
    std::size_t end = colon + 1;
    while (end < text.size() && std::isdigit(static_cast<unsigned char>(text[end]))) ++end;
    if (end == colon + 1 || text.compare(end, 2, ": ") != 0 || colon == 0) continue;
    error.file = text.substr(0, colon);
    error.line = std::stoi(text.substr(colon + 1, end - colon - 1));
    error.message = text.substr(end + 2);
    return true;
  }
  return false;
}

// The name a glslang message is about: its leading 'quoted' token ("'main' : function already
// has a body").
std::string quoted_name(const std::string& message) {
  if (message.empty() || message[0] != '\'') return {};
  const std::size_t close = message.find('\'', 1);
  return close == std::string::npos ? std::string() : message.substr(1, close - 1);
}

// A type as GLSL spells it: "float", "vec3", "VolumeSample", "float[4]".
std::string glsl_type(const glslang::TType& type) {
  std::string text;
  if (type.getBasicType() == glslang::EbtVoid) {
    text = "void";
  } else if (type.isStruct()) {
    text = type.getTypeName().c_str();
  } else if (type.getBasicType() == glslang::EbtFloat || type.getBasicType() == glslang::EbtInt ||
             type.getBasicType() == glslang::EbtUint || type.getBasicType() == glslang::EbtBool ||
             type.getBasicType() == glslang::EbtDouble) {
    // glslang's "syntactic" form, less qualifiers and precision; it writes array sizes.
    text = type.getCompleteString(true, false, false).c_str();
    text.erase(0, text.find_first_not_of(' '));
    return text;
  } else {
    text = type.getBasicTypeString().c_str();
  }
  if (type.isArray()) text += "[]";
  return text;
}

std::string parameter_qualifier(const glslang::TQualifier& qualifier) {
  switch (qualifier.storage) {
    case glslang::EvqOut:
      return "out ";
    case glslang::EvqInOut:
      return "inout ";
    case glslang::EvqConstReadOnly:
      return "const ";
    default:
      return "";
  }
}

bool is_by_value_vec3(const glslang::TType& type) {
  const glslang::TStorageQualifier storage = type.getQualifier().storage;
  return type.getBasicType() == glslang::EbtFloat && type.isVector() && type.getVectorSize() == 3 &&
         !type.isArray() && (storage == glslang::EvqIn || storage == glslang::EvqConstReadOnly);
}

FunctionDefinition definition_of(glslang::TIntermAggregate& function) {
  FunctionDefinition definition;
  const std::string mangled = function.getName().c_str();  // "vkvol_volume(vf3;"
  definition.name = mangled.substr(0, mangled.find('('));
  definition.file = function.getLoc().getStringNameOrNum(false);
  definition.line = function.getLoc().line;
  const glslang::TType& returns = function.getType();
  std::string parameters;
  std::vector<const glslang::TType*> parameter_types;
  glslang::TIntermSequence& sequence = function.getSequence();
  if (!sequence.empty() && sequence[0]->getAsAggregate() != nullptr) {
    for (TIntermNode* node : sequence[0]->getAsAggregate()->getSequence()) {
      const glslang::TIntermSymbol* parameter = node->getAsSymbolNode();
      if (parameter == nullptr) continue;
      const glslang::TType& type = parameter->getType();
      parameters += (parameters.empty() ? "" : ", ") + parameter_qualifier(type.getQualifier()) +
                    glsl_type(type) + " " + parameter->getName().c_str();
      parameter_types.push_back(&type);
    }
  }
  definition.signature = glsl_type(returns) + " " + definition.name + "(" + parameters + ")";
  definition.volume_shape = returns.isStruct() && !returns.isArray() &&
                            returns.getTypeName() == "VolumeSample" &&
                            parameter_types.size() == 1 && is_by_value_vec3(*parameter_types[0]);
  return definition;
}

// The function definitions of the tree's top level; their bodies define none.
class DefinitionCollector : public glslang::TIntermTraverser {
 public:
  bool visitAggregate(glslang::TVisit, glslang::TIntermAggregate* node) override {
    if (node->getOp() != glslang::EOpFunction) return true;
    definitions.push_back(definition_of(*node));
    return false;
  }

  std::vector<FunctionDefinition> definitions;
};

// The text with its comments blanked out, newlines kept, so that offsets keep their lines.
std::string without_comments(const std::string& text) {
  std::string out = text;
  for (std::size_t i = 0; i + 1 < out.size(); ++i) {
    if (out[i] == '/' && out[i + 1] == '/') {
      for (; i < out.size() && out[i] != '\n'; ++i) out[i] = ' ';
    } else if (out[i] == '/' && out[i + 1] == '*') {
      const std::size_t close = out.find("*/", i + 2);
      const std::size_t end = close == std::string::npos ? out.size() : close + 2;
      for (; i < end; ++i) {
        if (out[i] != '\n') out[i] = ' ';
      }
      --i;
    }
  }
  return out;
}

std::vector<std::string> words_of(const std::string& text) {
  std::istringstream stream(text);
  std::vector<std::string> words;
  for (std::string word; stream >> word;) words.push_back(word);
  return words;
}

}  // namespace

std::vector<FunctionDefinition> volume_functions_in_source(const std::string& file,
                                                           const std::string& text) {
  // RETURN_TYPE vkvol_volume(PARAMETERS) {
  static const std::regex kDefinition(
      R"(([A-Za-z_][A-Za-z0-9_]*)\s+vkvol_volume\s*\(([^()]*)\)\s*\{)");
  const std::string code = without_comments(text);
  std::vector<FunctionDefinition> definitions;
  for (auto match = std::sregex_iterator(code.begin(), code.end(), kDefinition);
       match != std::sregex_iterator(); ++match) {
    FunctionDefinition definition;
    definition.name = kVolumeFunctionName;
    definition.file = file;
    definition.line =
        1 + static_cast<int>(std::count(code.begin(), code.begin() + match->position(0), '\n'));
    const std::string returns = (*match)[1].str();
    std::string parameters;
    int vec3_by_value = 0;
    int count = 0;
    std::istringstream list((*match)[2].str());
    for (std::string parameter; std::getline(list, parameter, ',');) {
      std::vector<std::string> words = words_of(parameter);
      if (words.empty() || (words.size() == 1 && words[0] == "void")) continue;
      ++count;
      std::string written;
      for (const std::string& word : words) written += (written.empty() ? "" : " ") + word;
      parameters += (parameters.empty() ? "" : ", ") + written;
      // [in | const] [precision] vec3 NAME
      std::size_t type = words.size() >= 2 ? words.size() - 2 : 0;
      bool by_value = words[type] == "vec3";
      for (std::size_t i = 0; i < type; ++i) {
        static const std::set<std::string> kByValue = {"in", "const", "highp", "mediump", "lowp"};
        by_value = by_value && kByValue.contains(words[i]);
      }
      vec3_by_value += by_value ? 1 : 0;
    }
    definition.signature = returns + " " + kVolumeFunctionName + "(" + parameters + ")";
    definition.volume_shape = returns == "VolumeSample" && count == 1 && vec3_by_value == 1;
    definitions.push_back(std::move(definition));
  }
  return definitions;
}

std::string ShaderError::to_string() const {
  if (file.empty()) return message;
  return file + (line > 0 ? ":" + std::to_string(line) : "") + ": " + message;
}

std::vector<ShaderError> parse_glslang_log(const std::string& log) {
  std::istringstream lines(log);
  std::string line;
  std::vector<ShaderError> errors;
  while (std::getline(lines, line)) {
    line = trim_right(line);
    if (line.empty() || line.find("compilation errors.") != std::string::npos) continue;
    if (line.find("compilation terminated") != std::string::npos) continue;
    if (!errors.empty() && std::isspace(static_cast<unsigned char>(line[0]))) {
      errors.back().message += "\n" + line;  // "No function definition (body) found:\n    f("
      continue;
    }
    std::string prefix;
    if (line.rfind("ERROR: ", 0) == 0) {
      line = line.substr(7);
    } else if (line.rfind("WARNING: ", 0) == 0) {
      line = line.substr(9);
      prefix = "warning: ";
    }
    ShaderError error;
    if (!split_location(line, error)) error.message = line;
    error.message = prefix + error.message;
    errors.push_back(std::move(error));
  }
  return errors;
}

std::vector<FunctionDefinition> function_definitions(const glslang::TIntermediate& intermediate) {
  DefinitionCollector collector;
  if (TIntermNode* root = intermediate.getTreeRoot()) root->traverse(&collector);
  return std::move(collector.definitions);
}

std::optional<CompileMessage> explain_compile_errors(
    const std::vector<ShaderError>& errors, const std::vector<FunctionDefinition>& definitions,
    const std::vector<std::string>& user_files) {
  auto join = [](const std::vector<ShaderError>& shown) {
    std::string text;
    for (const ShaderError& error : shown) text += (text.empty() ? "" : "\n") + error.to_string();
    return text;
  };
  if (user_files.empty()) {
    if (errors.empty()) return std::nullopt;
    return CompileMessage{join(errors), false};
  }
  auto is_user_file = [&](const std::string& file) {
    return std::find(user_files.begin(), user_files.end(), file) != user_files.end();
  };
  std::vector<const FunctionDefinition*> user_definitions;
  for (const FunctionDefinition& definition : definitions) {
    if (is_user_file(definition.file)) user_definitions.push_back(&definition);
  }

  // The contract: a user's file defines the volume function once, of its one shape.
  const std::string must_define =
      std::string("a user volume file must define ") + kVolumeFunction + kSeeDocs;
  std::vector<ShaderError> contract;
  std::vector<const FunctionDefinition*> volume_functions;
  bool has_volume_function = false;
  for (const FunctionDefinition* definition : user_definitions) {
    if (definition->name != kVolumeFunctionName) continue;
    volume_functions.push_back(definition);
    has_volume_function = has_volume_function || definition->volume_shape;
  }
  if (!has_volume_function) {
    for (const FunctionDefinition* definition : volume_functions) {
      contract.push_back({definition->file, definition->line,
                          "defines " + definition->signature + ", but " + must_define});
    }
  }
  const bool user_file_errors = std::any_of(
      errors.begin(), errors.end(), [&](const auto& error) { return is_user_file(error.file); });
  // After an error in the user's files the tree stops where glslang did: no definition there
  // does not mean none in the file.
  if (!errors.empty() && volume_functions.empty() && !user_file_errors) {
    auto renamed = std::find_if(user_definitions.begin(), user_definitions.end(),
                                [](const auto* definition) { return definition->volume_shape; });
    if (renamed != user_definitions.end()) {
      contract.push_back({(*renamed)->file, (*renamed)->line,
                          "defines " + (*renamed)->signature + ", but " + must_define});
    } else {
      contract.push_back({user_files.front(), 0,
                          std::string("does not define ") + kVolumeFunction +
                              ", the function a user volume file must define" + kSeeDocs});
    }
  }

  // An error in vkvol's shaders about a function the user's file defines too: the user's
  // definition came first (vkvol's shaders compile on their own), so it is the one to rename.
  std::vector<bool> explained(errors.size(), false);
  std::set<const FunctionDefinition*> clashing;
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if (is_user_file(errors[i].file)) continue;
    const std::string name = quoted_name(errors[i].message);
    if (name.empty() || name == kVolumeFunctionName) continue;
    auto clash = std::find_if(user_definitions.begin(), user_definitions.end(),
                              [&](const auto* definition) { return definition->name == name; });
    if (clash == user_definitions.end()) continue;
    explained[i] = true;
    if (!clashing.insert(*clash).second) continue;
    const std::string why =
        name == "main"
            ? std::string(
                  "defines main(), the entry point of vkvol's technique shader: a user "
                  "volume file defines ") +
                  kVolumeFunction + " and the functions it calls, no entry point" + kSeeDocs
            : "defines " + name + "(), which vkvol's shaders define too (" + errors[i].file + ":" +
                  std::to_string(errors[i].line) +
                  "): a user volume file's own functions need names of their own" + kSeeDocs;
    contract.push_back({(*clash)->file, (*clash)->line, why});
  }
  if (errors.empty() && contract.empty()) return std::nullopt;

  // glslang's errors in the user's files as they are; vkvol's after the user's first, or after
  // a broken contract, follow from it.
  std::vector<ShaderError> shown = contract;
  bool after_user_error = !contract.empty();
  int follow = 0;
  for (std::size_t i = 0; i < errors.size(); ++i) {
    ShaderError error = errors[i];
    if (is_user_file(error.file)) {
      if (quoted_name(error.message) == kVolumeFunctionName &&
          error.message.find("already has a body") != std::string::npos) {
        error.message +=
            std::string(": a user volume file defines ") + kVolumeFunction + " once" + kSeeDocs;
      }
      shown.push_back(error);
      after_user_error = true;
    } else if (explained[i] || (error.file.empty() && !contract.empty())) {
      continue;  // told by the contract's message (the linker's missing body, a clash)
    } else if (after_user_error) {
      ++follow;
    } else {
      shown.push_back(error);
    }
  }
  std::string text = join(shown);
  if (follow > 0) {
    text += "\n(" + std::to_string(follow) +
            (follow == 1 ? " further error in vkvol's shaders follows"
                         : " further errors in vkvol's shaders follow") +
            " from " + (shown.size() == 1 ? "it" : "these") + ")";
  }
  const bool blames_user = !contract.empty() || user_file_errors;
  return CompileMessage{text, blames_user};
}

}  // namespace vkvol
