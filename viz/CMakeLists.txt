# viz/: VTK output (frames, .pvd series, box), headless OSMesa renders and plots of a run.
# Depends on sim/, voronoi/ and on Debian's VTK 9.1 (libvtk9-dev) + libOSMesa (libosmesa6-dev).

# Debian's VTK-targets.cmake declares VTK::mpi with a link interface of MPI::MPI_C, and
# find_package(VTK) fails at generate time unless that target exists. FindMPI's C component
# needs the C language enabled (the project itself is C++ only). cohpack never links the MPI
# modules, so an empty stand-in target is enough when no MPI is installed.
enable_language(C)
find_package(MPI QUIET COMPONENTS C)
if(NOT TARGET MPI::MPI_C)
  add_library(MPI::MPI_C INTERFACE IMPORTED)
endif()

find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore
  CommonDataModel
  CommonExecutionModel
  IOXML
  IOXMLParser
  IOImage
  IOMovie
  IOOggTheora
  FiltersSources
  RenderingCore
  RenderingOpenGL2
  RenderingAnnotation
  RenderingFreeType
  RenderingContext2D
  RenderingContextOpenGL2
  ChartsCore
  ViewsContext2D
  InteractionStyle)

find_library(COHPACK_OSMESA_LIBRARY NAMES OSMesa REQUIRED)
find_path(COHPACK_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
# libogg (libogg-dev, a dependency of libvtk9-dev's libtheora-dev): movie.cpp counts the frames
# of the Ogg/Theora file it wrote.
find_library(COHPACK_OGG_LIBRARY NAMES ogg REQUIRED)
find_path(COHPACK_OGG_INCLUDE_DIR ogg/ogg.h REQUIRED)

# The GLX -> OSMesa shim (see osmesa_shim.cpp). An OBJECT library, and its object file is an
# INTERFACE source of cohpack_viz, so it is compiled into every executable that links
# cohpack_viz (a static-library member would be dropped as unreferenced).
add_library(cohpack_viz_glshim OBJECT osmesa_shim.cpp)
target_include_directories(cohpack_viz_glshim SYSTEM PRIVATE ${COHPACK_OSMESA_INCLUDE_DIR})
set_target_properties(cohpack_viz_glshim PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(cohpack_viz STATIC
  offscreen.cpp
  vtk_output.cpp
  render.cpp
  plots.cpp
  paraview_script.cpp
  output_observer.cpp
  frame_reader.cpp
  report_figures.cpp
  movie.cpp
)
target_include_directories(cohpack_viz PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_features(cohpack_viz PUBLIC cxx_std_20)  # std::span in the headers
target_include_directories(cohpack_viz SYSTEM PRIVATE ${COHPACK_OSMESA_INCLUDE_DIR}
  ${COHPACK_OGG_INCLUDE_DIR})
target_link_libraries(cohpack_viz
  # PUBLIC: the headers use vtkSmartPointer/vtkPolyData/vtkImageData; tests read .vtp and .png.
  # cohpack_campaign: report_figures draws the report's figure plans; cohpack_voronoi: the local
  # solid fraction of the frames and its plot (voronoi.hpp in viz.hpp and plots.hpp).
  PUBLIC cohpack_sim cohpack_voronoi cohpack_campaign VTK::CommonCore VTK::CommonDataModel VTK::IOXML VTK::IOImage
  PRIVATE VTK::CommonExecutionModel VTK::FiltersSources
    VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingAnnotation VTK::RenderingFreeType
    VTK::RenderingContext2D VTK::RenderingContextOpenGL2 VTK::ChartsCore VTK::ViewsContext2D
    VTK::InteractionStyle VTK::IOXMLParser VTK::IOMovie VTK::IOOggTheora ${COHPACK_OGG_LIBRARY}
  # Usage requirements of every executable that renders: libOSMesa as a direct dependency (so
  # VTK's gl* calls bind to OSMesa, not glvnd's libGL), libdl for the shim's dlsym, and
  # -rdynamic so the shim's glXGetProcAddress*/glewInit are exported from the executable.
  INTERFACE ${COHPACK_OSMESA_LIBRARY} ${CMAKE_DL_LIBS})
target_link_options(cohpack_viz INTERFACE -rdynamic)
target_sources(cohpack_viz INTERFACE $<TARGET_OBJECTS:cohpack_viz_glshim>)
