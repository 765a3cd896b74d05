// The balloons' shadow map: depth only.
void main() {}
