// A failed compile told in the terms of whoever wrote the failing file. glslang reports a user
// volume function of the wrong shape where vkvol's shaders call it, and its error recovery then
// reports errors in vkvol's files that only follow from the user's; here the user's files are
// checked against the volume function's contract on the parsed tree, and what follows from a
// mistake in them is summarised rather than shown as vkvol's fault.
#pragma once

#include <optional>
#include <set>
#include <string>
#include <vector>

namespace glslang {
class TIntermediate;
}

namespace vkvol {

// The function a user volume file defines, as shaders/include/march.glsl calls it.
inline constexpr const char* kVolumeFunction = "VolumeSample vkvol_volume(vec3 position)";
inline constexpr const char* kVolumeFunctionName = "vkvol_volume";

// One error: "file:line: message"; line 0 and no file for what glslang places nowhere (a link
// error), a line 0 with a file for one about a whole file.
struct ShaderError {
  std::string file;
  int line = 0;
  std::string message;

  std::string to_string() const;
};

// glslang's info log as errors: "ERROR: file:line: message" lines, an indented line continuing
// the one before it, the "N compilation errors" summary dropped.
std::vector<ShaderError> parse_glslang_log(const std::string& log);

// A function defined in a shader's parsed tree: its name, its signature written as GLSL
// ("float vkvol_volume(vec3 position)"), and whether it is the volume function's shape:
// returns VolumeSample and takes one vec3 by value (in or const in, any precision).
struct FunctionDefinition {
  std::string name;
  std::string signature;
  bool volume_shape = false;
  std::string file;
  int line = 0;
};

// Every function defined in `intermediate`'s tree; after a failed parse, those glslang finished
// parsing before it stopped.
std::vector<FunctionDefinition> function_definitions(const glslang::TIntermediate& intermediate);

// The definitions of the volume function in a file's source text, read from the text alone:
// glslang abandons the tree at some errors (an initializer that does not convert), and a
// definition of the wrong shape is then only seen here. Comments are skipped; macros are not
// expanded.
std::vector<FunctionDefinition> volume_functions_in_source(const std::string& file,
                                                           const std::string& text);

// The message of a compile whose includes named `user_files` (the files of an include map and
// those they include from their own folders), with glslang's `errors` (empty when it succeeded)
// and the tree's `definitions`: nullopt when there is nothing to report. With user files, the
// volume function's contract comes first (a definition of the wrong shape, none at all, a
// function that vkvol's shaders define too), then glslang's errors in the user's files as they
// are, and vkvol's own errors after those are counted, not shown. Without, glslang's errors.
struct CompileMessage {
  std::string text;
  bool blames_user = false;  // the message names the user's files as the cause
};
std::optional<CompileMessage> explain_compile_errors(
    const std::vector<ShaderError>& errors, const std::vector<FunctionDefinition>& definitions,
    const std::vector<std::string>& user_files);

}  // namespace vkvol
