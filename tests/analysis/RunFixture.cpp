#include "tests/analysis/RunFixture.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string>

#include "io/ThermoCsv.hpp"
#include "tests/analysis/GaussianNoise.hpp"

namespace grainfork::analysis::test {

namespace fs = std::filesystem;

namespace {

constexpr double kPeriod = 7.1e-4, kDt = 1.4e-5, kAmp = 2e-7, kRelaxDuration = 5.7e3;

std::string g(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

void write(const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    std::ofstream out(file, std::ios::binary);
    out << text;
    if (!out) throw std::runtime_error("cannot write " + file.string());
}

std::string stem(std::size_t index, double target) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%02zu_gamma_%.4e", index, target);
    return buf;
}

// Shear curve of the fixture: τ/σ_yy rises over γ ~ 3e-4, peaks near 1e-3, softens and is
// exactly μ_s from γ = 0.15 on.
double mu_curve(double gamma, double mu_s) {
    const double soft = gamma < 0.15 ? (1.0 - gamma / 0.15) * (1.0 - gamma / 0.15) : 0.0;
    return (1.0 - std::exp(-gamma / 3e-4)) * (mu_s + 0.12 * soft);
}
double p_curve(double gamma, double syy) {
    return syy * (1.02 + 0.08 * std::exp(-gamma / 0.01) * (1.0 - std::exp(-gamma / 3e-4)));
}
double z_curve(double gamma) {
    return 2.7 + 1.1 * std::exp(-gamma / 0.004);
}
double phi_curve(double gamma) {
    return 0.842 - 0.012 * gamma / 0.3 - 0.002 * (1 - std::exp(-gamma / 0.01));
}
// Damage: fast fall then ~log γ (the paper's FIG. ela_prop, qualitatively).
double damage_curve(double gamma, double scale) {
    return scale * (0.25 * (1.0 - std::exp(-gamma / 2e-3)) + 0.04 * std::log10(1.0 + gamma / 1e-3));
}

std::string spec_json(const std::string& kind, const std::string& parent, bool oscillatory) {
    std::string params =
        oscillatory
            ? R"({"amplitude": 2e-07, "period": 0.00071, "cycles": 40, "fit_cycles": 10, "dt": 1.4e-05})"
            : R"({"duration": 5700, "samples": 120})";
    return "{\"kind\": \"" + kind + "\", \"parent_snapshot\": \"" + parent +
           "\", \"parent_hash\": \"abc\", \"params\": " + params + ", \"spec_hash\": \"def\"}\n";
}

std::string result_json(const std::string& kind, const std::string& status,
                        const std::string& summary) {
    return "{\"kind\": \"" + kind + "\", \"status\": \"" + status +
           "\", \"parent_hash\": \"abc\", \"spec_hash\": \"def\", \"final_state_hash\": \"123\", "
           "\"summary\": " +
           summary + "}\n";
}

// oscillatory-shear / -bulk / -simple-shear record: strain γ(t) = A sin ωt, stress with the
// sign of docs/branches.md (G, K = −slope; G_s = +slope), a settling drift and noise.
void write_oscillation(const fs::path& dir, const std::string& kind, const std::string& parent,
                       double storage, double loss, double p0, GaussianNoise& rng,
                       std::size_t rows_override = 0, bool flat = false) {
    write(dir / "spec.json", spec_json(kind, parent, true));
    const double omega = 2 * std::numbers::pi / kPeriod;
    const std::size_t n = rows_override ? rows_override : std::size_t(40 * kPeriod / kDt) + 1;
    const double sign = kind == "oscillatory-simple-shear" ? 1.0 : -1.0;
    const double t_end = double(n - 1) * kDt;
    std::string s = "step,time,strain,stress,sxx,syy,sxy,P,tau,Z,ke\n";
    for (std::size_t k = 0; k < n; ++k) {
        const double t = double(k) * kDt;
        const double strain = kAmp * std::sin(omega * t);
        // drift: the packing settles after its velocities are zeroed (≫ the oscillation)
        const double drift = -3e-7 * (1.0 - std::exp(-t / (0.2 * t_end)));
        double osc = sign * kAmp * (storage * std::sin(omega * t) + loss * std::cos(omega * t));
        osc += 0.01 * storage * kAmp * rng.normal();
        double stress = 0, P = p0, sxx = p0, syy = p0, sxy = 0, tau = 0;
        if (kind == "oscillatory-shear") {
            stress = flat ? 0.0 : 1e-6 + drift + osc;
            sxx = p0 + stress, syy = p0 - stress;
        } else if (kind == "oscillatory-bulk") {
            P = flat ? p0 : p0 + drift + osc;
            stress = P;
            sxx = syy = P;
        } else {
            tau = flat ? 0.0 : 3e-5 + drift + osc;
            stress = tau, sxy = -tau;
        }
        s += std::to_string(k) + "," + g(t) + "," + g(strain) + "," + g(stress) + "," + g(sxx) +
             "," + g(syy) + "," + g(sxy) + "," + g(P) + "," + g(tau) + ",3.5,0\n";
    }
    write(dir / "timeseries.csv", s);
    write(dir / "result.json",
          result_json(kind, "ok",
                      "{\"storage_modulus\": " + g(storage) + ", \"loss_modulus\": " + g(loss) +
                          ", \"modulus\": " + g(storage) + ", \"fit_status\": \"ok\"}"));
}

struct RelaxSpec {
    double P0, Pc, Pbeta, Piota, tau0, tauc, taubeta, tauiota, Z0;
    bool flat = false, nan = false, result = true;
};

void write_relaxation(const fs::path& dir, const std::string& parent, const RelaxSpec& r,
                      GaussianNoise& rng) {
    write(dir / "spec.json", spec_json("relaxation", parent, false));
    std::string s = "step,time,P,tau,sxx,syy,sxy,Z,Z_nr,ke\n";
    const int n = 120;
    for (int k = 0; k <= n; ++k) {
        const double t =
            k == 0 ? 0.0 : 0.1 * std::pow(kRelaxDuration / 0.1, (k - 1) / double(n - 1));
        const double ep = std::exp(-std::pow(t / r.Piota, r.Pbeta));
        const double et = std::exp(-std::pow(t / r.tauiota, r.taubeta));
        double P = r.Pc + (r.P0 - r.Pc) * ep;
        double tau = r.tauc + (r.tau0 - r.tauc) * et;
        if (k > 0) {
            P += 2e-4 * std::abs(r.P0 - r.Pc) * rng.normal();
            tau += 2e-4 * std::abs(r.tau0 - r.tauc) * rng.normal();
        }
        if (r.flat) {
            tau = 0.0;
            P = r.P0 + (k > 0 ? 1e-9 * rng.normal() : 0.0);
        }
        if (r.nan && k == n / 2) P = std::nan("");
        const double z = r.Z0 * (0.6 + 0.4 * et);  // contacts are lost as the stress relaxes
        s += std::to_string(k * 1000) + "," + g(t) + "," + (std::isnan(P) ? "nan" : g(P)) + "," +
             g(tau) + "," + g(P) + "," + g(P) + "," + g(-tau) + "," + g(z) + "," + g(z) + ",0\n";
    }
    write(dir / "timeseries.csv", s);
    if (r.result)
        write(dir / "result.json",
              result_json("relaxation", "ok",
                          "{\"P_0\": " + g(r.P0) + ", \"tau_0\": " + g(r.tau0) + "}"));
}

}  // namespace

std::vector<double> fixture_strains() {
    std::vector<double> s = {0.0};
    for (int k = 0; k < 18; ++k) s.push_back(1e-4 * std::pow(0.3 / 1e-4, k / 17.0));
    return s;
}

fs::path fresh_dir(const std::string& name) {
    const fs::path d =
        fs::temp_directory_path() / ("grainfork_test_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

FixtureTruth write_run_fixture(const fs::path& dir, const FixtureSpec& spec) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    GaussianNoise rng(spec.seed * 7919 + 17);
    FixtureTruth truth;
    truth.target = fixture_strains();
    const double syy = spec.sigma_yy;

    if (spec.write_config)
        write(dir / "config.toml",
              "[system]\nn = " + std::to_string(spec.n) + "\nseed = " + std::to_string(spec.seed) +
                  "\nsize_ratio = 1.4\n\n[shear]\ndt = 0.005\nrate = " + g(spec.shear_rate) +
                  "\nsigma_yy = " + g(syy) + "\ngamma_max = 0.3\n\n[material]\nkn = 2.2\n");

    if (spec.write_thermo) {
        std::string t = ThermoCsv::header(true);
        std::uint64_t step = 0;
        for (int k = 0; k < 3; ++k, step += 1000)  // preparation rows (strain 0)
            t += std::to_string(step) + "," + g(step * 0.014) + ",0," + g(syy) + ",0," + g(syy) +
                 "," + g(syy) + ",0,3.9,0.84,1e-9,pressure,3.9,1170,0,27,27,0,0\n";
        const int rows = 1500;
        double psum = 0;
        int pn = 0;
        for (int k = 0; k <= rows; ++k, step += 1000) {
            // log-spaced below 1e-3, then uniform: the inset shows the elastic stage
            const double gamma = k < 100 ? (k == 0 ? 0.0 : 1e-6 * std::pow(1e3, k / 99.0))
                                         : 1e-3 + (0.3 - 1e-3) * (k - 100) / double(rows - 100);
            const double noise = 1.0 + spec.noise * rng.normal();
            const double tau = mu_curve(gamma, spec.mu_stationary) * syy * noise;
            const double P = p_curve(gamma, syy);
            if (gamma >= 0.15) psum += P, ++pn;
            const double I = spec.shear_rate / std::sqrt(P);
            t += std::to_string(step) + "," + g(gamma / spec.shear_rate) + "," + g(gamma) + "," +
                 g(P) + "," + g(tau) + "," + g(2 * P - syy) + "," + g(syy) + "," + g(-tau) + "," +
                 g(z_curve(gamma)) + "," + g(phi_curve(gamma)) + ",1e-8,shear," +
                 g(z_curve(gamma) - 0.1) + ",1000,100,27,27," + g(gamma * 27) + "," + g(I) + "\n";
        }
        truth.stationary_pressure = psum / pn;
        write(dir / "thermo.csv", t);
    }

    std::string snaps;
    for (std::size_t i = 0; i < truth.target.size(); ++i) {
        const double gamma = truth.target[i];
        const std::string st = stem(i, gamma);
        const std::string file = "snapshots/" + st + ".gfsnap";
        if (i) snaps += ",\n";
        snaps += "    {\"index\": " + std::to_string(i) + ", \"target_strain\": " + g(gamma) +
                 ", \"strain\": " + g(gamma * (1 + 1e-6)) +
                 ", \"step\": " + std::to_string(i * 100) +
                 ", \"time\": " + g(gamma / spec.shear_rate) + ", \"file\": \"" + file +
                 "\", \"state_hash\": \"h" + std::to_string(i) + "\", \"bytes\": 1000}";
        const fs::path b = dir / "branches" / st;
        const double dG = damage_curve(gamma, 1.0), dK = damage_curve(gamma, 0.8);
        const double G = spec.G0 * (1 - dG) * (1 + spec.modulus_scatter * rng.normal());
        const double K = spec.K0 * (1 - dK) * (1 + spec.modulus_scatter * rng.normal());
        truth.G.push_back(G), truth.G_loss.push_back(0.05 * G);
        truth.K.push_back(K), truth.K_loss.push_back(0.02 * K);
        const double p0 = p_curve(gamma, syy), tau0 = mu_curve(gamma, spec.mu_stationary) * syy;
        const bool deg = spec.degenerate;

        if (deg && i == kFailedShear) {
            write(b / "oscillatory-shear" / "spec.json",
                  spec_json("oscillatory-shear", file, true));
            write(b / "oscillatory-shear" / "result.json",
                  result_json("oscillatory-shear", "failed", "{}"));
            write(b / "oscillatory-shear" / "failure.json",
                  "{\"exit_status\": 3, \"attempts\": 2, \"stderr_tail\": \"step 812\\n"
                  "grainfork: blow-up: overlap 0.61 > 0.5 at step 813\\n\"}\n");
        } else {
            write_oscillation(b / "oscillatory-shear", "oscillatory-shear", file, G, 0.05 * G, p0,
                              rng, deg && i == kTooShort ? 5 : 0);
        }
        if (!(deg && i == kMissingBranches))
            write_oscillation(b / "oscillatory-bulk", "oscillatory-bulk", file, K, 0.02 * K, p0,
                              rng, 0, deg && i == kFlat);

        // Relaxation: residual stresses vanish with damage, compressed exponentials.
        RelaxSpec r;
        r.P0 = p0;
        r.Z0 = z_curve(gamma);
        r.Pc = p0 * 0.6 * std::exp(-gamma / 0.01);
        r.Pbeta = 1.3 + 0.4 * std::log10(1 + gamma / 1e-3) / 2.5;
        r.Piota = 150 + 400 * gamma / (gamma + 0.01);
        r.tau0 = tau0;
        r.tauc = tau0 * 0.5 * std::exp(-gamma / 0.01);
        r.taubeta = 1.6 + 0.5 * std::log10(1 + gamma / 1e-3) / 2.5;
        r.tauiota = 200 + 500 * gamma / (gamma + 0.01);
        r.flat = deg && i == kFlat;
        r.nan = deg && i == kTooShort;
        r.result = !(deg && i == kIncomplete);
        truth.P_0.push_back(r.P0), truth.P_c.push_back(r.Pc), truth.P_beta.push_back(r.Pbeta);
        truth.P_iota.push_back(r.Piota), truth.tau_0.push_back(r.tau0);
        truth.tau_c.push_back(r.tauc), truth.tau_beta.push_back(r.taubeta);
        truth.tau_iota.push_back(r.tauiota);
        if (!(deg && i == kMissingBranches)) write_relaxation(b / "relaxation", file, r, rng);
    }
    write(
        dir / "manifest.json",
        "{\n  \"format\": \"grainfork-run\",\n  \"format_version\": 1,\n  \"config_hash\": \"x\",\n"
        "  \"prepared_file\": \"prepared.gfsnap\",\n  \"prepared_hash\": \"p\",\n"
        "  \"prepared_step\": 0,\n  \"shear_status\": \"complete\",\n  \"checkpoint_hash\": \"\",\n"
        "  \"checkpoint_step\": 0,\n  \"final_hash\": \"f\",\n  \"snapshots\": [\n" +
            snaps + "\n  ]\n}\n");
    return truth;
}

}  // namespace grainfork::analysis::test
