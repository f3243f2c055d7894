// cellsynth bench: M cells in Verilated models of K cells each (one cellsynth_array, K
// instances of the cell behind wide ports), clocked in C++ over a stimulus file.
// Usage: harness STIMULUS OUT  (STIMULUS: uint32 M, uint32 C, then C*M uint16 words, a
// cell's inputs packed LSB first as the bench packs them; OUT receives M uint32 final
// state words). Prints the seconds the cycles took. The stimulus is laid into each model's
// port words before the clock starts, as the gate backend's lanes are packed before its
// own: the timed loop copies a cycle's words into the ports and clocks each model once.
#include "Vcellsynth_array.h"
#include "verilated.h"
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#ifndef CELLS_PER_MODEL
#error "compile with -DCELLS_PER_MODEL=.. -DREGION_BITS=.. -DPOLICY_BITS=.. -DSUCCESS_BITS=.."
#endif

static const unsigned K = CELLS_PER_MODEL;
static const unsigned R = REGION_BITS, P = POLICY_BITS, S = SUCCESS_BITS;
// A port's 32-bit words in a model: K cells of `width` bits each.
static constexpr unsigned words_of(unsigned width) { return (K * width + 31) / 32; }
static const unsigned WR = words_of(R), W1 = words_of(1), WP = words_of(P), WS = words_of(S);
static const unsigned WORDS = WR + 3 * W1 + WP + WS;   // one model's inputs for one cycle

static void put(uint32_t* a, size_t lsb, unsigned width, uint32_t v) {
    for (unsigned b = 0; b < width; b++, lsb++)
        a[lsb / 32] |= uint32_t((v >> b) & 1u) << (lsb % 32);
}

static uint32_t get(const uint32_t* a, size_t lsb, unsigned width) {
    uint32_t v = 0;
    for (unsigned b = 0; b < width; b++, lsb++) v |= ((a[lsb / 32] >> (lsb % 32)) & 1u) << b;
    return v;
}

int main(int argc, char** argv) {
    if (argc != 3) { std::fprintf(stderr, "usage: harness STIMULUS OUT\n"); return 2; }
    std::FILE* in = std::fopen(argv[1], "rb");
    if (!in) { std::perror(argv[1]); return 2; }
    uint32_t M = 0, C = 0;
    if (std::fread(&M, 4, 1, in) != 1 || std::fread(&C, 4, 1, in) != 1) return 2;
    std::vector<uint16_t> stim(size_t(M) * C);
    if (std::fread(stim.data(), 2, stim.size(), in) != stim.size()) return 2;
    std::fclose(in);
    const size_t models = (M + K - 1) / K;         // the last one's missing cells idle at 0
    std::vector<uint32_t> packed(size_t(C) * models * WORDS, 0);
    for (uint32_t t = 0; t < C; t++)
        for (size_t m = 0; m < models; m++) {
            uint32_t* at = packed.data() + (size_t(t) * models + m) * WORDS;
            uint32_t *region = at, *detect = region + WR, *rx_valid = detect + W1,
                     *listen = rx_valid + W1, *rx_policy = listen + W1,
                     *rx_success = rx_policy + WP;
            for (unsigned i = 0; i < K && m * K + i < M; i++) {
                uint32_t w = stim[size_t(t) * M + m * K + i];
                put(region, size_t(i) * R, R, w & ((1u << R) - 1)); w >>= R;
                put(detect, i, 1, w & 1); w >>= 1;
                put(rx_valid, i, 1, w & 1); w >>= 1;
                put(listen, i, 1, w & 1); w >>= 1;
                put(rx_policy, size_t(i) * P, P, w & ((1u << P) - 1)); w >>= P;
                put(rx_success, size_t(i) * S, S, w & ((1u << S) - 1));
            }
        }
    VerilatedContext ctx;
    std::vector<std::unique_ptr<Vcellsynth_array>> cells;
    cells.reserve(models);
    for (size_t m = 0; m < models; m++) {
        cells.emplace_back(new Vcellsynth_array{&ctx});
        Vcellsynth_array& c = *cells.back();
        c.rst = 0; c.clk = 0;
        c.eval();
    }
    auto start = std::chrono::steady_clock::now();
    for (uint32_t t = 0; t < C; t++)
        for (size_t m = 0; m < models; m++) {
            const uint32_t* at = packed.data() + (size_t(t) * models + m) * WORDS;
            Vcellsynth_array& c = *cells[m];
            std::memcpy(c.region.data(), at, 4 * WR); at += WR;
            std::memcpy(c.detect.data(), at, 4 * W1); at += W1;
            std::memcpy(c.rx_valid.data(), at, 4 * W1); at += W1;
            std::memcpy(c.listen.data(), at, 4 * W1); at += W1;
            std::memcpy(c.rx_policy.data(), at, 4 * WP); at += WP;
            std::memcpy(c.rx_success.data(), at, 4 * WS);
            c.clk = 0; c.eval();
            c.clk = 1; c.eval();
        }
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::FILE* out = std::fopen(argv[2], "wb");
    for (uint32_t cell = 0; cell < M; cell++) {
        const Vcellsynth_array& c = *cells[cell / K];
        unsigned i = cell % K;
        uint32_t state = (get(c.tx_policy.data(), size_t(i) * P, P) << S)
                         | get(c.tx_success.data(), size_t(i) * S, S);
        std::fwrite(&state, 4, 1, out);
    }
    std::fclose(out);
    std::printf("%.6f\n", seconds);
    return 0;
}
