// cellsynth bench: M Verilated cell instances looped in C++ over a stimulus file.
// Usage: harness STIMULUS OUT  (STIMULUS: uint32 M, uint32 C, then C*M uint16 words;
// OUT receives M uint32 final state words). Prints the seconds the cycles took.
#include "Vcellsynth_cell.h"
#include "verilated.h"
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#ifndef REGION_BITS
#error "compile with -DREGION_BITS=.. -DPOLICY_BITS=.. -DSUCCESS_BITS=.."
#endif

int main(int argc, char** argv) {
    if (argc != 3) { std::fprintf(stderr, "usage: harness STIMULUS OUT\n"); return 2; }
    std::FILE* in = std::fopen(argv[1], "rb");
    if (!in) { std::perror(argv[1]); return 2; }
    uint32_t M = 0, C = 0;
    if (std::fread(&M, 4, 1, in) != 1 || std::fread(&C, 4, 1, in) != 1) return 2;
    std::vector<uint16_t> stim(size_t(M) * C);
    if (std::fread(stim.data(), 2, stim.size(), in) != stim.size()) return 2;
    std::fclose(in);
    VerilatedContext ctx;
    std::vector<std::unique_ptr<Vcellsynth_cell>> cells;
    cells.reserve(M);
    for (uint32_t i = 0; i < M; i++) {
        cells.emplace_back(new Vcellsynth_cell{&ctx});
        Vcellsynth_cell& c = *cells.back();
        c.rst = 0; c.clk = 0; c.region = 0; c.detect = 0; c.rx_valid = 0; c.listen = 0;
        c.rx_policy = 0; c.rx_success = 0;
        c.eval();
    }
    const unsigned R = REGION_BITS, P = POLICY_BITS, S = SUCCESS_BITS;
    auto start = std::chrono::steady_clock::now();
    for (uint32_t t = 0; t < C; t++) {
        const uint16_t* row = stim.data() + size_t(t) * M;
        for (uint32_t i = 0; i < M; i++) {
            Vcellsynth_cell& c = *cells[i];
            uint32_t w = row[i];
            c.region = w & ((1u << R) - 1); w >>= R;
            c.detect = w & 1; w >>= 1;
            c.rx_valid = w & 1; w >>= 1;
            c.listen = w & 1; w >>= 1;
            c.rx_policy = w & ((1u << P) - 1); w >>= P;
            c.rx_success = w & ((1u << S) - 1);
            c.clk = 0; c.eval();
            c.clk = 1; c.eval();
        }
    }
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::FILE* out = std::fopen(argv[2], "wb");
    for (uint32_t i = 0; i < M; i++) {
        uint32_t state = (uint32_t(cells[i]->tx_policy) << S) | cells[i]->tx_success;
        std::fwrite(&state, 4, 1, out);
    }
    std::fclose(out);
    std::printf("%.6f\n", seconds);
    return 0;
}
