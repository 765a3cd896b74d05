// x^n for a whole n below 1024, by repeated squaring. Where n is a constant (a material's
// shininess, the sky glow's exponents) the compiler unrolls the loop and folds the bit tests:
// x^28 costs 6 multiplications where pow() costs a log and an exp (several times more on llvmpipe).
float whole_power(float x, int n) {
    float result = 1.0;
    for (int bit = 0; bit < 10; ++bit) {
        if ((n & (1 << bit)) != 0) result *= x;
        x *= x;
    }
    return result;
}
