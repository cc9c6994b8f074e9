// The two sides of the paired before/after comparison (side.cpp).
#pragma once

void* fj_ba_before_make(const char* what);
double fj_ba_before_run(void* work, long n);
void fj_ba_before_destroy(void* work);
void* fj_ba_after_make(const char* what);
double fj_ba_after_run(void* work, long n);
void fj_ba_after_destroy(void* work);
