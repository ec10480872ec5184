# fuzz.mk: `make fuzz`, the scene parser and the PLY reader under libFuzzer
# (included by the Makefile).
#
#   make fuzz                      build build-fuzz/fuzz_parse and fuzz for 60 s, then
#                                  build-fuzz/fuzz_ply (core/mesh.c's PLY reader) for 60 s
#   make fuzz FUZZ_SECONDS=600     longer
#   make fuzz-build                only build
#   build-fuzz/fuzz_parse FILE     replay one input (a reproducer, a scene)
#
# Needs clang with libFuzzer (Debian: clang, libclang-rt-14-dev) and assimp.
# Everything is written under build-fuzz/: the working corpus (seeded, on
# every run, from scenes/*.pbrt, tests/data/*.pbrt, tests/fuzz_regress/ and
# the target's built-in seeds, and kept between runs so coverage
# accumulates), the dictionary and the artifacts.  A
# crash, leak, timeout or out-of-memory fails the make and prints the
# reproducer; copy it into tests/fuzz_regress/ so that `make test` replays
# it (tests/fuzz_regress_test.c).

FUZZ_SECONDS ?= 60
FUZZ_CC      ?= clang
FUZZ_BUILD   := build-fuzz
FUZZ_BIN     := $(FUZZ_BUILD)/fuzz_parse
FUZZ_CORPUS  := $(FUZZ_BUILD)/corpus
FUZZ_ARTS    := $(FUZZ_BUILD)/artifacts
# The parser and what it links against; nothing else of drt is needed.
FUZZ_SRCS    := tests/fuzz_parse.c core/parse.c core/transform.c core/mesh.c core/spectrum.c \
                core/status.c core/log.c
FUZZ_CFLAGS  := -std=c11 -D_GNU_SOURCE -g -O1 -fno-omit-frame-pointer \
                -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
                $(shell pkg-config --cflags assimp 2>/dev/null)
FUZZ_LIBS    := $(shell pkg-config --libs assimp 2>/dev/null) -lm
FUZZ_DICT    := $(FUZZ_BUILD)/pbrt.dict
FUZZ_FLAGS   := -max_len=65536 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
                -dict=$(abspath $(FUZZ_DICT))
# The dictionary: pbrt's words, so that mutations make directives, not noise.
FUZZ_WORDS   := AttributeBegin AttributeEnd Attribute ActiveTransform AreaLightSource Accelerator \
                ConcatTransform CoordinateSystem CoordSysTransform ColorSpace Camera Film \
                Integrator Include Import Identity LightSource LookAt MakeNamedMaterial \
                MakeNamedMedium Material MediumInterface NamedMaterial ObjectBegin ObjectEnd \
                ObjectInstance Option PixelFilter ReverseOrientation Rotate Shape Sampler Scale \
                TransformBegin TransformEnd Transform Translate TransformTimes Texture WorldBegin \
                WorldEnd StartTime EndTime All true false sphere disk trianglemesh plymesh \
                bilinearmesh loopsubdiv cylinder curve bezier bspline flat ribbon width0 width1 degree \
                basis diffuse conductor dielectric thindielectric \
                coateddiffuse interface mix matte metal glass mirror plastic uber phong point spot \
                distant infinite goniometric projection perspective orthographic rgb image \
                gbuffer spectral halton sobol zsobol paddedsobol stratified independent pmj02bn \
                box gaussian mitchell triangle sinc whitted path volpath imagemap checkerboard \
                constant scale radius indices P N uv st fov lensradius focaldistance \
                xresolution yresolution pixelsamples xsamples ysamples maxdepth filename \
                reflectance roughness eta k L I from to power twosided cropwindow screenwindow \
                inc.pbrt a.pbrt b.pbrt self.pbrt empty.pbrt bad.pbrt opts.pbrt quad.ply knot.ply \
                range.ply degen.ply tri.obj tri_bin.ply garbage.ply notamesh.ply \
                [ ] 0 -1 1e38 -1e38 3.4028235e38 1e-45 0x1p-149 2147483647 -2147483648 \
                4294967296 nan inf 1e999
FUZZ_TYPES   := integer float point2 vector2 point3 point vector3 vector normal3 normal rgb \
                color xyz blackbody spectrum string bool texture
# Assimp is not instrumented; its one-time globals are not the parser's leaks.
FUZZ_ENV     := ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 \
                UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

# The PLY reader: inputs are PLY files (seeded from every PLY in the repository).
FUZZ_PLY_BIN    := $(FUZZ_BUILD)/fuzz_ply
FUZZ_PLY_CORPUS := $(FUZZ_BUILD)/corpus_ply
FUZZ_PLY_SRCS   := tests/fuzz_ply.c core/mesh.c core/status.c core/log.c

.PHONY: fuzz fuzz-build fuzz-ply

fuzz-build: $(FUZZ_BIN) $(FUZZ_DICT) $(FUZZ_PLY_BIN)

$(FUZZ_PLY_BIN): $(FUZZ_PLY_SRCS) $(wildcard core/*.h) tests/fuzz.mk
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -o $@ $(FUZZ_PLY_SRCS) $(FUZZ_LIBS)

fuzz-ply: $(FUZZ_PLY_BIN)
	@mkdir -p $(FUZZ_PLY_CORPUS) $(FUZZ_ARTS)
	@for f in scenes/*.ply tests/data/*.ply; do \
	  [ -f "$$f" ] && head -c 65536 "$$f" >$(FUZZ_PLY_CORPUS)/seed-$$(echo "$$f" | tr / _); done; true
	@rm -f $(FUZZ_ARTS)/*
	@echo "fuzz: $(FUZZ_PLY_BIN) for $(FUZZ_SECONDS) s on $(FUZZ_PLY_CORPUS) ($$(ls $(FUZZ_PLY_CORPUS) | wc -l) inputs)"
	@$(FUZZ_ENV) $(abspath $(FUZZ_PLY_BIN)) -max_len=65536 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
	  -max_total_time=$(FUZZ_SECONDS) -artifact_prefix=$(abspath $(FUZZ_ARTS))/ $(abspath $(FUZZ_PLY_CORPUS)) \
	  >$(FUZZ_BUILD)/fuzz_ply.log 2>&1; rc=$$?; \
	tail -n 12 $(FUZZ_BUILD)/fuzz_ply.log; \
	arts=$$(ls $(FUZZ_ARTS) 2>/dev/null); \
	if [ $$rc != 0 ] || [ -n "$$arts" ]; then \
	  echo "fuzz: FAILED (exit $$rc); full log: $(FUZZ_BUILD)/fuzz_ply.log"; \
	  for a in $$arts; do echo "fuzz: reproducer: $(FUZZ_ARTS)/$$a"; done; \
	  exit 1; \
	fi; \
	echo "fuzz: PLY reader: no finding in $(FUZZ_SECONDS) s"

$(FUZZ_BIN): $(FUZZ_SRCS) $(wildcard core/*.h) tests/fuzz.mk
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -o $@ $(FUZZ_SRCS) $(FUZZ_LIBS)

$(FUZZ_DICT): tests/fuzz.mk
	@mkdir -p $(@D)
	@{ for w in $(FUZZ_WORDS); do printf '"%s"\n' "$$w"; done; \
	   for t in $(FUZZ_TYPES); do printf '"\\"%s "\n' "$$t"; done; \
	   printf '"\\""\n"#"\n"\\x0a"\n'; } >$@

# The fuzzer changes directory (into its private include directory), so
# every path it is given is absolute.
fuzz: $(FUZZ_BIN) $(FUZZ_DICT)
	@mkdir -p $(FUZZ_CORPUS) $(FUZZ_ARTS)
	@for f in scenes/*.pbrt tests/data/*.pbrt tests/fuzz_regress/*; do \
	  [ -f "$$f" ] && cp "$$f" $(FUZZ_CORPUS)/seed-$$(echo "$$f" | tr / _); done; true
	@DRT_FUZZ_SEEDS=$(abspath $(FUZZ_CORPUS)) $(FUZZ_BIN)
	@rm -f $(FUZZ_ARTS)/*
	@echo "fuzz: $(FUZZ_BIN) for $(FUZZ_SECONDS) s on $(FUZZ_CORPUS) ($$(ls $(FUZZ_CORPUS) | wc -l) inputs)"
	@$(FUZZ_ENV) $(abspath $(FUZZ_BIN)) $(FUZZ_FLAGS) -max_total_time=$(FUZZ_SECONDS) \
	  -artifact_prefix=$(abspath $(FUZZ_ARTS))/ $(abspath $(FUZZ_CORPUS)) \
	  >$(FUZZ_BUILD)/fuzz.log 2>&1; rc=$$?; \
	tail -n 25 $(FUZZ_BUILD)/fuzz.log; \
	arts=$$(ls $(FUZZ_ARTS) 2>/dev/null); \
	if [ $$rc != 0 ] || [ -n "$$arts" ]; then \
	  echo "fuzz: FAILED (exit $$rc); full log: $(FUZZ_BUILD)/fuzz.log"; \
	  for a in $$arts; do echo "fuzz: reproducer: $(FUZZ_ARTS)/$$a"; done; \
	  echo "fuzz: replay: $(FUZZ_BIN) REPRODUCER; keep it: cp REPRODUCER tests/fuzz_regress/"; \
	  exit 1; \
	fi; \
	echo "fuzz: no finding in $(FUZZ_SECONDS) s"
	@$(MAKE) --no-print-directory fuzz-ply
