<?xml version="1.0" encoding="utf-8"?>
<!--
  A row of spheres, one per glossy or layered BSDF of Mitsuba 3, on a diffuse
  floor under a large rectangular light, a small sphere light and a dim
  constant environment; a thin dielectric pane stands in front on the right.
  Used by benchmarks/vs_mitsuba.py to check Quasar's BSDFs against Mitsuba 3.
  Left to right: roughconductor (GGX, Au), roughconductor (Beckmann, Cu),
  roughdielectric (GGX, bk7), plastic (nonlinear), roughplastic (Beckmann),
  roughplastic (GGX, int_ior water), conductor (Ag).
-->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="12"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="55"/>
        <transform name="to_world">
            <lookat origin="0, 2.4, 7.2" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="384"/>
            <integer name="height" value="192"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <emitter type="constant">
        <rgb name="radiance" value="0.12, 0.14, 0.2"/>
    </emitter>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="2.5" y="1.2" z="1"/>
            <rotate x="1" y="0" z="0" angle="90"/>
            <translate x="0" y="4" z="1"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="5, 4.6, 4"/>
        </emitter>
    </shape>

    <shape type="sphere">
        <point name="center" x="-2.5" y="2.2" z="3"/>
        <float name="radius" value="0.15"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="80, 80, 90"/>
        </emitter>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="8" y="6" z="1"/>
            <rotate x="1" y="0" z="0" angle="-90"/>
            <translate x="0" y="-0.5" z="0"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.45, 0.42"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-3.15" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.15"/>
            <string name="material" value="Au"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-2.1" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.05"/>
            <string name="material" value="Cu"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="-1.05" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="roughdielectric">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.1"/>
            <string name="int_ior" value="bk7"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.6, 0.08, 0.06"/>
            <boolean name="nonlinear" value="true"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="1.05" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.2"/>
            <rgb name="diffuse_reflectance" value="0.1, 0.45, 0.15"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="2.1" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.08"/>
            <string name="int_ior" value="water"/>
            <rgb name="diffuse_reflectance" value="0.15, 0.2, 0.6"/>
            <rgb name="specular_reflectance" value="0.8"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="3.15" y="0" z="0"/>
        <float name="radius" value="0.48"/>
        <bsdf type="conductor">
            <string name="material" value="Ag"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.45" y="0.6" z="1"/>
            <rotate x="0" y="1" z="0" angle="20"/>
            <translate x="2.6" y="0.1" z="1.3"/>
        </transform>
        <bsdf type="thindielectric"/>
    </shape>
</scene>
