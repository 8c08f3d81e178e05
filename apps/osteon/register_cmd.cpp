// osteon register --template generic|MANIFEST PATIENT_MESH[=PART[,PART...]]... -o OUT.json
//                 [--report REPORT.json] [-q]
// Exit status: 0, or 2 with one message naming the file and why (nothing written), 1 internal.
#include "register_cmd.hpp"

#include <osteon/registration/register.hpp>
#include <osteon/registration/template.hpp>

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace osteon::cli {

struct RegisterCommand::Args {
  std::string templ = "generic";
  std::vector<std::string> meshes;
  std::string out;
  std::string report;
  bool quiet = false;
};

RegisterCommand add_register_command(CLI::App& app) {
  RegisterCommand c;
  c.args = std::make_shared<RegisterCommand::Args>();
  auto& a = *c.args;
  c.cmd = app.add_subcommand("register", "label a patient's bone meshes (CT/MRI segmentations) from the generic model");
  c.cmd->add_option("--template", a.templ, "'generic' (the shipped template) or a labelled osteon-anatomy/1 manifest")
      ->capture_default_str();
  c.cmd->add_option("meshes", a.meshes, "patient meshes: FILE (its stem names the part) or FILE=PART[,PART...]")
      ->required();
  c.cmd->add_option("-o,--output", a.out, "the patient's labelled manifest (osteon-anatomy/1)")->required();
  c.cmd->add_option("--report", a.report, "the registration report (JSON)");
  c.cmd->add_flag("-q,--quiet", a.quiet, "no progress or summary on stderr");
  return c;
}

namespace {
int bad(const std::string& msg) {
  fmt::print(stderr, "osteon: {}\n", msg);
  return 2;
}

registration::PatientInput parse_input(const std::string& spec) {
  registration::PatientInput in;
  const auto eq = spec.rfind('=');
  if (eq == std::string::npos || spec.find('/', eq) != std::string::npos) {
    in.mesh = spec;
    return in;
  }
  in.mesh = spec.substr(0, eq);
  std::string parts = spec.substr(eq + 1);
  std::size_t start = 0;
  while (start <= parts.size()) {
    const auto comma = parts.find(',', start);
    std::string p = parts.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!p.empty()) in.parts.push_back(p);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return in;
}
}  // namespace

int RegisterCommand::run() const {
  const auto& a = *args;
  const std::filesystem::path tpath = a.templ == "generic" ? registration::generic_template_path()
                                                             : std::filesystem::path(a.templ);
  auto tmpl = registration::load_template(tpath);
  if (!tmpl) return bad(tmpl.error().message);
  std::vector<registration::PatientInput> inputs;
  for (const auto& m : a.meshes) {
    auto in = parse_input(m);
    if (in.mesh.empty()) return bad(fmt::format("'{}': no mesh file before '='", m));
    if (in.parts.empty() && m.find('=') != std::string::npos && m.find('/', m.rfind('=')) == std::string::npos)
      return bad(fmt::format("{}: no part after '='", in.mesh.string()));
    inputs.push_back(std::move(in));
  }
  registration::RegisterOptions opt;
  if (!a.quiet) opt.progress = [](std::string_view s) { fmt::print(stderr, "osteon register: {}\n", s); };
  auto reg = registration::register_patient(*tmpl, inputs, opt);
  if (!reg) return bad(reg.error().message);
  // Both or neither: the report to a temporary, the manifest (written whole), then the report
  // into place; any failure removes what was written.
  std::error_code ec;
  const std::filesystem::path report_tmp = a.report + ".tmp";
  if (!a.report.empty()) {
    std::ofstream f(report_tmp, std::ios::binary | std::ios::trunc);
    f << registration::report_to_json(*reg);
    f.close();
    if (!f) {
      std::filesystem::remove(report_tmp, ec);
      return bad(fmt::format("{}: cannot write the report", a.report));
    }
  }
  if (auto ok = registration::save_registration(*reg, a.out); !ok) {
    if (!a.report.empty()) std::filesystem::remove(report_tmp, ec);
    return bad(ok.error().message);
  }
  if (!a.report.empty()) {
    std::filesystem::rename(report_tmp, a.report, ec);
    if (ec) {
      std::filesystem::remove(report_tmp, ec);
      std::filesystem::remove(a.out, ec);
      return bad(fmt::format("{}: cannot write the report", a.report));
    }
  }
  if (!a.quiet) fmt::print(stderr, "{}", registration::report_summary(*reg));
  return 0;
}

}  // namespace osteon::cli
