#include "app/cli.h"

int main(int argc, char** argv) { return cofsweep::app::run_cli(argc, argv); }
