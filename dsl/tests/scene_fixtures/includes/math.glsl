// math: a stand-in include for the scene tests' fixture library.
//
// inputs:  none. outputs: dp_square. units: none. range: any finite float.

float dp_square(float x) { return x * x; }
