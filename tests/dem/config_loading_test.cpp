// The DEM sections of the INI configuration: values, validation with file/line/key, command-line overrides.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "rstdem/common/error.hpp"
#include "rstdem/common/ini.hpp"
#include "rstdem/dem/config.hpp"
#include "scratch.hpp"

namespace rstdem::dem {
namespace {

const char* kValid = R"(# thesis-like EEPA particles
[material]
density_kg_m3 = 1070
shear_modulus_Pa = 1e6
poisson_ratio = 0.28
restitution = 0.1
static_friction = 0.3
rolling_friction = 0.9
rotation_restricted = true
plasticity_ratio = 0.75
slope_exponent = 1.5
tensile_exponent = 7.7
surface_energy_J_m2 = 5.64   # real scale: 40 J/m2 at s = 7 would be 5.714
pull_off_force_N = -2.0e-4

[wall]
static_friction = 0.1
restitution = 0.1

[particles]
mean_diameter_m = 0.289e-3
std_diameter_m = 0.094e-3
min_diameter_m = 0.10e-3
max_diameter_m = 0.5285e-3
coarse_graining_factor = 7

[contact]
normal_model = eepa
rolling_model = type_c
friction_reference = elastic_adhesive

[simulation]
rayleigh_fraction = 0.1
seed = 42
)";

struct TempIni {
  std::string path;
  explicit TempIni(const std::string& text, const std::string& name = "config_test.ini") {
    path = rstdem::test::scratch_path(std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" + name)
               .string();
    std::ofstream(path) << text;
  }
  ~TempIni() { std::filesystem::remove(path); }
};

DemConfig load(const std::string& path, const std::vector<std::string>& overrides = {}) {
  return read_dem_config(ini::Config::load(path, dem_options(), overrides));
}

std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  TempIni f(text);
  try {
    load(f.path, overrides);
  } catch (const InputError& e) {
    std::string msg = e.what();
    const auto at = msg.find(f.path);
    return at == std::string::npos ? msg : "FILE" + msg.substr(at + f.path.size());
  }
  return "no error";
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(ConfigLoading, ReadsAllSectionsAndCoarseGrains) {
  TempIni f(kValid);
  const DemConfig c = load(f.path);
  EXPECT_EQ(c.material.density_kg_m3, 1070);
  EXPECT_TRUE(c.material.rotation_restricted);
  EXPECT_EQ(c.material.tensile_exponent, 7.7);
  EXPECT_EQ(c.contact.normal_model, NormalModel::eepa);
  EXPECT_EQ(c.contact.rolling_model, RollingModel::type_c);
  EXPECT_EQ(c.contact.friction_reference, FrictionReference::elastic_adhesive);
  EXPECT_EQ(c.simulation.seed, 42);
  EXPECT_EQ(c.simulation.gravity_m_s2, 9.81);  // default
  EXPECT_NEAR(c.model.sizes.min_diameter_m, 0.70e-3, 1e-15);
  EXPECT_NEAR(c.model.material.surface_energy_J_m2, 7 * 5.64, 1e-12);
  EXPECT_NEAR(c.model.material.pull_off_force_N, -49 * 2.0e-4, 1e-15);
  ASSERT_TRUE(c.has_time_step);
  EXPECT_NEAR(c.time_step.time_step_s, 3.8998927677e-06, 1e-15);
}

TEST(ConfigLoading, CommandLineOverridesWin) {
  TempIni f(kValid);
  const DemConfig c = load(f.path, {"--material.static_friction", "0.744", "--contact.normal_model=hertz"});
  EXPECT_EQ(c.material.static_friction, 0.744);
  EXPECT_EQ(c.contact.normal_model, NormalModel::hertz);
  const auto cfg = ini::Config::load(f.path, dem_options(), {"--material.static_friction", "0.744"});
  EXPECT_EQ(cfg.source("material.static_friction").file, "command line");
  EXPECT_EQ(cfg.source("material.restitution").line, 6);
}

TEST(ConfigLoading, UnknownKeyNamesFileLineAndKey) {
  EXPECT_EQ(error_of(replace(kValid, "poisson_ratio = 0.28", "poison_ratio = 0.28")).substr(0, 45),
            "FILE:5: field 'material.poison_ratio': unknow");
  EXPECT_NE(error_of(replace(kValid, "poisson_ratio = 0.28", "poison_ratio = 0.28")).find("poisson_ratio"),
            std::string::npos);  // lists the known keys
}

TEST(ConfigLoading, WrongTypeNamesFileLineAndKey) {
  EXPECT_EQ(error_of(replace(kValid, "plasticity_ratio = 0.75", "plasticity_ratio = abc")).substr(0, 57),
            "FILE:10: field 'material.plasticity_ratio': invalid value");
  EXPECT_EQ(error_of(replace(kValid, "rotation_restricted = true", "rotation_restricted = maybe")).substr(0, 54),
            "FILE:9: field 'material.rotation_restricted': invalid ");
}

TEST(ConfigLoading, OutOfRangeValuesNameTheirLine) {
  EXPECT_NE(error_of(replace(kValid, "plasticity_ratio = 0.75", "plasticity_ratio = 1.0")).find("FILE:10: field 'material.plasticity_ratio'"),
            std::string::npos);
  EXPECT_NE(error_of(replace(kValid, "plasticity_ratio = 0.75", "plasticity_ratio = -0.1")).find("FILE:10:"), std::string::npos);
  EXPECT_NE(error_of(replace(kValid, "restitution = 0.1\nstatic_friction = 0.3", "restitution = 0\nstatic_friction = 0.3"))
                .find("FILE:6: field 'material.restitution'"), std::string::npos);
  EXPECT_NE(error_of(replace(kValid, "restitution = 0.1\n\n[particles]", "restitution = 1.5\n\n[particles]"))
                .find("FILE:18: field 'wall.restitution'"), std::string::npos);
  EXPECT_NE(error_of(replace(kValid, "min_diameter_m = 0.10e-3", "min_diameter_m = -0.10e-3")).find("FILE:23: field 'particles.min_diameter_m'"),
            std::string::npos);
  EXPECT_NE(error_of(replace(kValid, "pull_off_force_N = -2.0e-4", "pull_off_force_N = 2.0e-4")).find("negative = attractive"),
            std::string::npos);
  EXPECT_NE(error_of(replace(kValid, "normal_model = eepa", "normal_model = jkr")).find("FILE:28: field 'contact.normal_model'"),
            std::string::npos);
  EXPECT_NE(error_of(kValid, {"--material.plasticity_ratio", "1.2"}).find("command line: field 'material.plasticity_ratio'"),
            std::string::npos);
}

TEST(ConfigLoading, ThreadsDefaultToOneAndMustBePositive) {
  TempIni f(kValid);
  EXPECT_EQ(load(f.path).simulation.threads, 1);
  EXPECT_EQ(load(f.path, {"--simulation.threads", "2"}).simulation.threads, 2);
  EXPECT_NE(error_of(replace(kValid, "seed = 42", "seed = 42\nthreads = 0")).find("FILE:35: field 'simulation.threads'"),
            std::string::npos);
  EXPECT_NE(error_of(kValid, {"--simulation.threads", "-3"}).find("must be >= 1"), std::string::npos);
}

TEST(ConfigLoading, TimeStepAboveStableLimitIsRefused) {
  const std::string text = replace(kValid, "rayleigh_fraction = 0.1", "rayleigh_fraction = 0.1\ntime_step_s = 1e-4");
  const std::string err = error_of(text);
  EXPECT_EQ(err.substr(0, 39), "FILE:34: field 'simulation.time_step_s'");
  EXPECT_NE(err.find("too large"), std::string::npos);
  TempIni f(kValid);
  EXPECT_NO_THROW(load(f.path, {"--simulation.time_step_s", "5e-6"}));
}

TEST(ConfigLoading, MissingRequiredKeyIsNamed) {
  EXPECT_NE(error_of(replace(kValid, "density_kg_m3 = 1070\n", "")).find("field 'material.density_kg_m3': missing required key"),
            std::string::npos);
}

}  // namespace
}  // namespace rstdem::dem
