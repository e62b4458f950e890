// Calls Gone() and Here(), as lib/b.h and lib/missing.cc say; "Quoted()" in a string is code.
int Here();
const char* kName = "Quoted()";
